// Where the lost-person time of a run goes, and how long the robot takes to find the person
// again. Computed from the trace and the scenario (not from what the controller believed), so
// that time no controller can help with is told apart from time that is the controller's doing:
//   no box, person in view: the person's centre and head top are in the image, but the
//       controller had no box it accepted (tracker dropouts, occlusion windows, occluders);
//   person out of image: neither point pair is in the image, and the person was in reach;
//   person out of reach: out of the image while the person walks faster than the base's speed
//       limit, or stands where no tilt inside its limits frames them (too close for the lens).
// The three are disjoint; a step counts in at most one of them.
//
// Re-acquisition: an outage is a run of steps in which the person is out of the image or hidden
// (the trace's `in_image` and `visible`, set by the simulator by its one rule: walls, occluders
// and occlusion windows; sim/README.md). Its re-acquisition time runs from the first step after
// it at which the person is in the image and visible, to the first step with an accepted box
// (diagnostics.target_lost false). Outages the controller never noticed (no lost step in them
// and a box at their end) give 0 s. Back-in-view spells shorter than kMinAvailableSpell_s that
// end in another outage are part of the outage; a longer spell without an accepted box, or one
// cut off by the end of the run, counts as missed.
//
// Refused boxes: steps at which the limit layer refused a returning box, far from the
// prediction with a poor appearance score (diagnostics.box_refused; control/README.md).
#pragma once

#include <vector>

#include "pantilt/robot/trace.h"
#include "pantilt/sim/scenario.h"

namespace pantilt::sim {

constexpr double kMinAvailableSpell_s = 0.5;

struct LostAccounting {
  int steps = 0;
  int lost_steps = 0;               // diagnostics.target_lost
  int no_box_in_view_steps = 0;
  int out_of_image_steps = 0;
  int out_of_reach_steps = 0;
  std::vector<double> reacquire_s;  // one per outage that ended and was re-acquired, in order
  int reacquire_missed = 0;         // back in view, never re-acquired (see above)
  int refused_boxes = 0;            // diagnostics.box_refused
};

// Per-step geometry the accounting uses, exposed for tests.
struct StepView {
  bool in_image = false;      // the trace's in_image: centre and head top inside the image
  bool hidden = false;        // in the image but not visible (a wall, occluder or window)
  bool out_of_reach = false;  // see above; only meaningful while !in_image
};

// `previous` is the row before (nullptr for the first row): the person's speed is taken between
// the two.
StepView ViewAt(const Scenario& scenario, const robot::TraceRow& row,
                const robot::TraceRow* previous);

LostAccounting AccountLostTime(const Scenario& scenario, const std::vector<robot::TraceRow>& rows);

// Median of the samples; NaN when there are none.
double Median(std::vector<double> samples);

}  // namespace pantilt::sim
