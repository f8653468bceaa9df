#!/usr/bin/python3
"""Writes the binary seed files of dxl_parser_fuzz and controller_fuzz (the YAML seeds of
scenario_loader_fuzz are written by hand). Deterministic: the same script gives the same bytes.

    /usr/bin/python3 tests/fuzz/make_seeds.py
"""
import pathlib
import random
import struct

CORPUS = pathlib.Path(__file__).resolve().parent / "corpus"


def crc16(data):
    """Dynamixel Protocol 2.0 CRC-16 (polynomial 0x8005, no reflection, initial 0)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def packet(dxl_id, instruction, params=b""):
    body = bytes([0xFF, 0xFF, 0xFD, 0x00, dxl_id]) + struct.pack("<H", len(params) + 3)
    body += bytes([instruction]) + params
    return body + struct.pack("<H", crc16(body))


def parser_seeds():
    # First byte: the chunk size the target feeds the parser in (1 + byte % 32).
    ping = packet(1, 0x01)
    read_position = packet(1, 0x02, struct.pack("<HH", 132, 4))
    torque_on = packet(2, 0x03, struct.pack("<H", 64) + b"\x01")
    goal_velocity = packet(2, 0x03, struct.pack("<Hi", 104, -50))
    sync_read = packet(0xFE, 0x82, struct.pack("<HH", 132, 4) + b"\x01\x02")
    status = packet(1, 0x55, b"\x00" + struct.pack("<i", 2048))
    broken_crc = bytearray(ping)
    broken_crc[-1] ^= 0xFF
    return {
        "ping": b"\x00" + ping,
        "read-position-bytewise": b"\x00" + read_position,
        "torque-then-velocity": b"\x07" + torque_on + goal_velocity,
        "sync-read": b"\x1f" + sync_read,
        "status": b"\x03" + status,
        "garbage-then-ping": b"\x05" + b"\xff\xff\xfd\xff\x00\x13" + ping,
        "broken-crc": b"\x00" + bytes(broken_crc) + ping,
    }


def controller_seed(rng, controller, flags, mpc, steps):
    # FuzzedDataProvider takes integers from the end: the last byte picks the controller, the
    # one before the flags, the one before that the MPC settings; the rest decodes observations.
    body = bytes(rng.randrange(256) for _ in range(steps * 40))
    return body + bytes([mpc, flags, controller])


def controller_seeds():
    rng = random.Random(20240608)
    servo, ipopt, ceres = 0, 1, 2
    drift, height, smooth, per_axis, hold, margin, indoor, tight = (1 << i for i in range(8))
    return {
        "servo": controller_seed(rng, servo, 0, 0, 24),
        "servo-estimators": controller_seed(rng, servo, drift | height | smooth, 0, 24),
        "servo-tight-per-axis": controller_seed(rng, servo, tight | per_axis | hold, 0, 24),
        "ipopt": controller_seed(rng, ipopt, 0, 0x1a, 12),
        "ipopt-exact-indoor": controller_seed(rng, ipopt, indoor | margin, 0x42, 12),
        "ipopt-estimators-tight": controller_seed(rng, ipopt, drift | height | tight, 0x0b, 12),
        "ceres": controller_seed(rng, ceres, 0, 0x1b, 12),
        "ceres-estimators-cold": controller_seed(rng, ceres, drift | height | per_axis, 0x8c, 12),
    }


def write(target, seeds):
    folder = CORPUS / target
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in seeds.items():
        (folder / name).write_bytes(data)


if __name__ == "__main__":
    write("dxl_parser_fuzz", parser_seeds())
    write("controller_fuzz", controller_seeds())
