#!/usr/bin/python3
"""Rewrites a NanoTrack backbone or head into an equivalent graph that OpenCV 4.6's CPU backend
runs faster. The arithmetic is the same up to float summation order; nothing is approximated.

Why (measured with Debian's OpenCV 4.6 on one thread, perception/README.md "Speed"): its
depthwise convolution has a vectorised kernel only for 3x3 kernels and only when the input row it
is given is at least 18 floats wide (with symmetric padding it is given the unpadded input; with
asymmetric padding it pads the input first); otherwise it runs a scalar loop at about 2 us per channel whatever
the map size, and a MatMul whose both operands are computed tensors runs as a slow generic
InnerProduct. Three rewrites follow from that:

1. Depthwise 5x5 convolution with a constant kernel (any stride, padding 2): split the kernel
   into four 3x3 parts at offsets (oy, ox) in {0, 2}^2 (each tap in exactly one part, the rest
   zero); each part is a depthwise 3x3 convolution on the same input with asymmetric padding
   (top 2 - oy, left 2 - ox, bottom oy, right ox), and their Sum is the 5x5 result. The bias
   goes to the first part only.
2. Depthwise 3x3 stride-1 convolution whose input is narrower than 18 (the heads' 15 x 15 and
   16 x 16 maps; needs shape inference): pad more columns on the right, so the padded input is at
   least 18 wide and the padding asymmetric, and Slice the extra output columns off. A constant
   2x2 depthwise kernel (v3's head) becomes a 3x3 one first (zero last row and column, one more
   row and column of padding after the input).
3. MatMul(A [1, M, K], Reshape(X [1, K, h, w]) -> [1, K, h*w]) (the head's pointwise
   correlation, A from the template): a 1x1 Convolution of X with weight Reshape(A) [M, K, 1, 1],
   whose output [1, M, h, w] has the same elements in the same order.

Usage: rewrite_onnx_speed.py IN.onnx OUT.onnx [NAME=N,C,H,W ...]
  NAME=... fixes an input's shape for shape inference (rewrite 2); without it, inputs keep the
  shapes the file declares. Needs Debian's python3-onnx. Prints what it rewrote.
"""
import sys

import numpy as np
import onnx
from onnx import helper, numpy_helper, shape_inference

MIN_FAST_INPUT_WIDTH = 18


def attributes(node):
    return {a.name: helper.get_attribute_value(a) for a in node.attribute}


def set_attribute(node, name, value):
    for a in list(node.attribute):
        if a.name == name:
            node.attribute.remove(a)
    node.attribute.append(helper.make_attribute(name, value))


class Rewriter:
    def __init__(self, model, input_shapes):
        self.graph = model.graph
        self.initializers = {t.name: t for t in self.graph.initializer}
        self.serial = 0
        for i in self.graph.input:
            if i.name in input_shapes:
                dims = i.type.tensor_type.shape.dim
                for d, v in zip(dims, input_shapes[i.name]):
                    d.ClearField("dim_param")
                    d.dim_value = v
        inferred = shape_inference.infer_shapes(model)
        self.shapes = {v.name: [d.dim_value for d in v.type.tensor_type.shape.dim]
                       for v in list(inferred.graph.value_info) + list(inferred.graph.output)}
        self.producer = {o: n for n in self.graph.node for o in n.output}
        self.counts = {"depthwise 5x5 -> 4 x 3x3": 0, "depthwise 2x2 as 3x3": 0,
                       "narrow depthwise 3x3 widened": 0, "MatMul -> 1x1 Conv": 0}

    def fresh(self, base):
        self.serial += 1
        return f"{base}__fast{self.serial}"

    def constant(self, base, array):
        name = self.fresh(base)
        self.graph.initializer.append(numpy_helper.from_array(np.asarray(array), name))
        return name

    def depthwise(self, node):
        """(weight, kernel side, attributes) of a depthwise Conv; weight is an array when it is a
        constant, else the name of the computed tensor (the head's template kernels)."""
        if node.op_type != "Conv" or len(node.input) < 2:
            return None
        a = attributes(node)
        if node.input[1] in self.initializers:
            w = numpy_helper.to_array(self.initializers[node.input[1]])
            shape = list(w.shape)
        else:
            w = node.input[1]
            shape = self.shapes.get(w)
        if (not shape or len(shape) != 4 or shape[1] != 1 or shape[2] != shape[3]
                or a.get("group", 1) != shape[0] or shape[0] <= 1):
            return None
        if any(d != 1 for d in a.get("dilations", [1, 1])):
            return None
        return w, shape[2], a

    def split_5x5(self, node, w, k, a):
        pads = list(a.get("pads", [0, 0, 0, 0]))
        # A computed kernel (the head's 4x4 template kernel) is left alone: split with Slice and
        # Mul it measured no faster, as OpenCV re-packs computed weights on every call.
        if k != 5 or pads != [2, 2, 2, 2] or not isinstance(w, np.ndarray):
            return None
        base = node.name or node.output[0]
        bias = node.input[2] if len(node.input) > 2 else None
        nodes, parts = [], []
        for oy in (0, 2):
            for ox in (0, 2):
                part = np.zeros((w.shape[0], 1, 3, 3), dtype=w.dtype)
                for i in range(3):
                    for j in range(3):
                        # Taps with index 2 on an axis belong to the part at offset 0.
                        if (oy == 2 and i == 0) or (ox == 2 and j == 0):
                            continue
                        part[:, 0, i, j] = w[:, 0, oy + i, ox + j]
                inputs = [node.input[0], self.constant(base + "_w", part)]
                if bias is not None and not parts:
                    inputs.append(bias)
                out = self.fresh(base + "_part")
                # Asymmetric padding: OpenCV pads the input itself, 2 columns wider, which is
                # wide enough for its fast 3x3 kernel from 16 columns on (the 255 search crop;
                # the 127 template's 8 x 8 maps stay on the slow path, once per Init).
                nodes.append(helper.make_node(
                    "Conv", inputs, [out], name=out, group=int(w.shape[0]), kernel_shape=[3, 3],
                    pads=[2 - oy, 2 - ox, oy, ox], strides=list(a.get("strides", [1, 1]))))
                parts.append(out)
        nodes.append(helper.make_node("Sum", parts, list(node.output), name=base + "_sum"))
        self.counts["depthwise 5x5 -> 4 x 3x3"] += 1
        return nodes

    def widen_3x3(self, node, w, k, a):
        shape = self.shapes.get(node.input[0])
        pads = list(a.get("pads", [0, 0, 0, 0]))
        if (any(s != 1 for s in a.get("strides", [1, 1])) or not shape or len(shape) != 4
                or shape[3] == 0 or shape[3] >= MIN_FAST_INPUT_WIDTH):
            return None
        if k == 2 and isinstance(w, np.ndarray):
            # A 2x2 kernel is the top-left corner of a 3x3 one with one more row and column of
            # padding after the input.
            padded = np.zeros((w.shape[0], 1, 3, 3), dtype=w.dtype)
            padded[:, :, :2, :2] = w
            node.input[1] = self.constant((node.name or node.output[0]) + "_w3", padded)
            set_attribute(node, "kernel_shape", [3, 3])
            pads = [pads[0], pads[1], pads[2] + 1, pads[3] + 1]
            self.counts["depthwise 2x2 as 3x3"] += 1
        elif k != 3:
            return None
        # Asymmetric padding makes OpenCV pad the input itself, so the kernel sees the padded
        # width; the extra output columns are sliced off (relative end: any input size).
        extra = max(1, MIN_FAST_INPUT_WIDTH - (shape[3] + pads[1] + pads[3]))
        set_attribute(node, "pads", [pads[0], pads[1], pads[2], pads[3] + extra])
        out = node.output[0]
        wide = self.fresh(out + "_wide")
        node.output[0] = wide
        base = node.name or out
        starts = self.constant(base + "_start", np.array([0], dtype=np.int64))
        ends = self.constant(base + "_end", np.array([-extra], dtype=np.int64))
        axes = self.constant(base + "_axis", np.array([3], dtype=np.int64))
        self.counts["narrow depthwise 3x3 widened"] += 1
        return [node, helper.make_node("Slice", [wide, starts, ends, axes], [out],
                                       name=base + "_crop")]

    def matmul_to_conv(self, node):
        if node.op_type != "MatMul":
            return None
        a_shape = self.shapes.get(node.input[0])
        reshape = self.producer.get(node.input[1])
        if reshape is None or reshape.op_type != "Reshape" or not a_shape or len(a_shape) != 3:
            return None
        x = reshape.input[0]
        x_shape = self.shapes.get(x)
        if not x_shape or len(x_shape) != 4 or x_shape[0] != 1 or a_shape[0] != 1:
            return None
        m, k = a_shape[1], a_shape[2]
        if x_shape[1] != k or self.shapes.get(node.input[1]) != [1, k, x_shape[2] * x_shape[3]]:
            return None
        base = node.name or node.output[0]
        weight = self.fresh(base + "_weight")
        shape = self.constant(base + "_shape", np.array([m, k, 1, 1], dtype=np.int64))
        self.counts["MatMul -> 1x1 Conv"] += 1
        return [helper.make_node("Reshape", [node.input[0], shape], [weight], name=weight),
                helper.make_node("Conv", [x, weight], list(node.output), name=base + "_conv",
                                 kernel_shape=[1, 1], pads=[0, 0, 0, 0], strides=[1, 1])]

    def run(self):
        rewritten = []
        for node in self.graph.node:
            replacement = self.matmul_to_conv(node)
            depthwise = self.depthwise(node)
            if replacement is None and depthwise is not None:
                replacement = (self.split_5x5(node, *depthwise) or
                               self.widen_3x3(node, *depthwise))
            rewritten.extend(replacement if replacement is not None else [node])
        del self.graph.node[:]
        self.graph.node.extend(rewritten)
        self.drop_dead_nodes()
        # The shapes inferred for the old graph would not all hold for the new one.
        del self.graph.value_info[:]

    def drop_dead_nodes(self):
        while True:
            used = {i for n in self.graph.node for i in n.input} | {o.name for o in self.graph.output}
            dead = [n for n in self.graph.node if not any(o in used for o in n.output)]
            if not dead:
                break
            for n in dead:
                self.graph.node.remove(n)
        used = {i for n in self.graph.node for i in n.input}
        for t in [t for t in self.graph.initializer if t.name not in used]:
            self.graph.initializer.remove(t)


def parse_shapes(args):
    shapes = {}
    for arg in args:
        name, _, dims = arg.partition("=")
        if not dims:
            raise SystemExit(f"bad input shape {arg!r}: expected NAME=N,C,H,W")
        shapes[name] = [int(v) for v in dims.split(",")]
    return shapes


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    model = onnx.load(sys.argv[1])
    rewriter = Rewriter(model, parse_shapes(sys.argv[3:]))
    rewriter.run()
    onnx.save(model, sys.argv[2])
    done = ", ".join(f"{n} {what}" for what, n in rewriter.counts.items())
    print(f"{sys.argv[1]} -> {sys.argv[2]}: {done}")


if __name__ == "__main__":
    main()
