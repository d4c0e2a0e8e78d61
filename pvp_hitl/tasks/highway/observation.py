"""The lane-structured observation of the ``highway`` task (issue 16): what the lane-changing expert reads.

highway-env's Kinematics observation lists the nearest vehicles as rows ``(presence, x, y, vx, vy, cos_h,
sin_h)`` sorted by distance, normalised to ranges meant for any road (x by 200 m, vx by 80 m/s). At
highway speed the quantities that decide an action are tiny in those units -- a leader 20 m ahead closing
at 15 m/s is ``x = 0.1, vx = -0.19``, a 0.5 m lateral offset is 0.04 -- and which row is the leader of
which lane must be inferred from the ``y`` columns. The lane observation states them directly, per lane,
in units where the decisive range spans ``[-1, 1]``. An imitation of the same expert learns to drive from
this observation and not from Kinematics (``bench/experiments/highway_observation.py``; the numbers:
``bench/README.md``, "The task modules' measured numbers").

:func:`lane_observation` is ``LANE_OBS_SIZE`` = 22 floats in ``[-1, 1]`` (each clipped):

* the ego (4): lateral offset from its lane's centre / 2 m; heading / 0.2 rad; speed / 20 m/s - 1;
  position across the road, -1 at one edge and +1 at the other;
* for each of the lanes left of, at and right of the ego's (``lane_index - 1``, ``lane_index``,
  ``lane_index + 1``; 6 each): exists (+1; -1 for a lane beyond the road); the gap to the lane's leader
  (bumper to bumper, capped at 100 m) / 50 m - 1; the leader's speed minus the ego's / 15 m/s; the
  inverse time to collision, closing speed / gap (1/s, capped at 2) - 1; the gap to the lane's follower
  and the follower's speed minus the ego's, in the same units. A vehicle is in a lane when its centre is
  within ``IN_LANE`` = 3 m of the lane's centre (the expert's rule), so a car changing lanes counts in
  both. A lane with no leader (follower) has the capped gap and a zero speed difference; a lane beyond
  the road reads as blocked: ``(-1, -1, 0, +1, -1, 0)``.
"""

from __future__ import annotations

import numpy as np

from pvp_hitl.tasks.highway.expert import HighwayState

LANE_OBS_SIZE = 22
IN_LANE = 3.0  # [m] a vehicle whose centre is within this of a lane's centre is in that lane
GAP_CAP = 100.0  # [m] gaps beyond this read as a free lane
_BLOCKED = (-1.0, -1.0, 0.0, 1.0, -1.0, 0.0)


def lane_observation(state: HighwayState) -> np.ndarray:
    """The 22-float lane-structured observation of ``state`` (module doc), float32 in ``[-1, 1]``."""
    ex, ey = float(state.ego_pos[0]), float(state.ego_pos[1])
    v = state.ego_speed
    lo, hi = state.road_limits
    out = [(ey - state.lane_center) / 2.0, state.ego_heading / 0.2, v / 20.0 - 1.0,
           2.0 * (ey - lo) / (hi - lo) - 1.0]
    dx = state.others_pos[:, 0] - ex
    gap = np.abs(dx) - 0.5 * (state.ego_size[0] + state.others_size[:, 0])
    dv = state.others_vel[:, 0] - v
    for k in (state.lane_index - 1, state.lane_index, state.lane_index + 1):
        if not 0 <= k < len(state.lane_centers):
            out.extend(_BLOCKED)
            continue
        in_lane = np.abs(state.others_pos[:, 1] - float(state.lane_centers[k])) < IN_LANE
        lead_gap, lead_dv = _nearest(in_lane & (dx > 0.0), dx, gap, dv)
        back_gap, back_dv = _nearest(in_lane & (dx <= 0.0), -dx, gap, dv)
        inverse_ttc = min(max(-lead_dv, 0.0) / max(lead_gap, 0.5), 2.0)
        out.extend((1.0, lead_gap / 50.0 - 1.0, lead_dv / 15.0, inverse_ttc - 1.0, back_gap / 50.0 - 1.0,
                    back_dv / 15.0))
    return np.clip(np.asarray(out, dtype=np.float32), -1.0, 1.0)


def _nearest(mask: np.ndarray, dist: np.ndarray, gap: np.ndarray, dv: np.ndarray) -> tuple[float, float]:
    """(gap capped at GAP_CAP, speed difference) of the nearest masked vehicle by ``dist``; free if none."""
    if not mask.any():
        return GAP_CAP, 0.0
    i = np.flatnonzero(mask)[np.argmin(dist[mask])]
    return min(float(gap[i]), GAP_CAP), float(dv[i])
