"""The one parameter schema of ARTFORMS-ROS (planner, arm, CMAC and task sequencing).

Every applicable ARM.INI parameter of the seed's Appendix F has an entry here, under its seed
name where that is a clear name and with its unit in the name where it has one (angles are in
degrees in configuration files because every seed value is; the code and the ROS topics use
radians). Each entry is a :class:`~artforms_ros.core.params.ParamSpec`, the one spec type the node
tables use too: the ROS nodes declare these parameters from this table, so a YAML file, a node
parameter and the documentation (``artforms params``) never disagree, and its ``change`` says
what a running node does with a new value (``RUNTIME``: the planner takes it, PRIM applies it).

A configuration file is YAML with the parameters under the key ``artforms`` (or at top level,
or in ROS form ``<node>: {ros__parameters: {...}}``). Unknown keys are refused.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from artforms_ros.core.errors import ConfigError
from artforms_ros.core.params import Change, ParamSpec, coerce, describe_line, markdown_rows, spec_table


P = ParamSpec
SCHEMA: tuple[ParamSpec, ...] = spec_table((
    # --- arm ---------------------------------------------------------------------------
    P("num_joints", 3, "int", "number of joints (2 is not redundant)", "", 2, 64, arm_ini="num_joints",
      change=Change.READ_ONLY),
    P("linkages", [10.0, 12.0, 15.0], "float_list", "link lengths, base to hand", "lu", 1e-6, length="n",
      arm_ini="linkages", change=Change.READ_ONLY),
    P("home_posture_deg", [90.0, 90.0, 90.0], "float_list",
      "initial (home) joint angles; 180 is straight, equal angles < 180 are the curvate arm", "deg", -720.0, 720.0,
      length="n", arm_ini="joints"),
    P("min_joints_deg", [10.0, 10.0, 10.0], "float_list", "lower joint stops", "deg", -720.0, 720.0, length="n",
      arm_ini="min_joints"),
    P("max_joints_deg", [210.0, 210.0, 210.0], "float_list", "upper joint stops", "deg", -720.0, 720.0, length="n",
      arm_ini="max_joints"),
    P("joint_directions", [1.0, 1.0, 1.0], "float_list", "+1 or -1 per joint: the robot's joint turns the "
      "planner's way (counter-clockwise) or the other way; planner angle = offset + direction x robot angle "
      "(artforms_ros/core/joint_map.py)", "", -1.0, 1.0, length="n", change=Change.READ_ONLY),
    P("joint_offsets_deg", [0.0, 0.0, 0.0], "float_list", "planner angle of each robot joint at its zero: "
      "[0, 180, 180, ...] for a URDF arm whose zero is straight (the planner's straight is 180)", "deg", -720.0,
      720.0, length="n", change=Change.READ_ONLY),
    P("ratchet", True, "bool", "once every non-base joint is inside [90, 180] deg those become hard stops "
      "(section 4.4.1.1)", "", arm_ini="ratchet"),
    # --- CMAC (LTM) ----------------------------------------------------------------------
    P("general", 64, "int", "CMAC generalization C: cells per receptive field (overlapping layers)", "cells", 1, 4096,
      arm_ini="general", change=Change.READ_ONLY),
    P("quantization_hand", 0.04, "float", "codon width of the two hand-direction inputs (seed q_h = 4 "
      "in 1/100 direction-cosine units)", "direction cosine", 1e-6, 2.0, arm_ini="quantization",
      change=Change.READ_ONLY),
    P("quantization_joint_deg", 0.8, "float", "codon width of each joint input (seed q_j = 8 in 1/10 deg)", "deg",
      1e-6, 360.0, arm_ini="quantization", change=Change.READ_ONLY),
    P("memsize", 20000, "int", "physical CMAC memory size M", "vectors", 1, 1 << 28, arm_ini="memsize",
      change=Change.READ_ONLY),
    P("tapered", "rectangular", "str", "receptive field shape", "", choices=("rectangular", "tapered"),
      arm_ini="tapered", change=Change.READ_ONLY),
    P("hashing", "mixed", "str", "address hash: well-mixed integer hash, or the seed's additive tables + "
      "modulus (reproduces the memory-size anomaly of section 4.8.9)", "", choices=("mixed", "unh"),
      change=Change.READ_ONLY),
    P("cmac_seed", 0, "int", "seed of the CMAC hash tables; when not given it is derived from `seed` "
      "(cmac_seed = seed mod 2^31), so one seed drives every random source", "", 0, 2**31 - 1,
      change=Change.READ_ONLY),
    P("eta", 0.5, "float", "CMAC learning rate (ARM.INI stores it as a power of 1/2: eta = 1 there means "
      "0.5)", "", 1e-6, 1.0, arm_ini="eta", change=Change.RUNTIME),
    # --- postural constraints (section 4.6) ---------------------------------------------
    P("constraints", 5, "int", "postural constraint: 5 = curvate (eq. 4.7), 0 = none", "", choices=(0, 5),
      arm_ini="constraints", change=Change.RUNTIME),
    P("kv", [1.0, 1.0], "float_list", "K vector: constraint coefficients of the non-base joints", "", -100.0, 100.0,
      length="n-1", arm_ini="kv", change=Change.RUNTIME),
    P("kv_schedule", [], "float_list", "K vector changes during a run (seed Table 5.1): rows [segment, "
      "k_2 .. k_n] (flat in ROS parameters), segments increasing; from a row's segment on K is its vector, "
      "before the first row `kv`; empty = `kv` throughout", ""),
    P("lambda", 0.5, "float", "postural constraint rate of eq. 4.7 in the seed's units; the joint "
      "change it adds is lambda / joint_scale times the constraint residual", "", 0.0, 100.0, arm_ini="lambda",
      change=Change.RUNTIME),
    P("joint_scale", 10.0, "float", "the seed's ratio of joint-increment to joint-angle resolution "
      "(0.01 deg vs 0.1 deg); divides lambda", "", 1e-6, 1e6, arm_ini="joint scale", change=Change.RUNTIME),
    P("postural_target", "end", "str", "posture at which eq. 4.7's gradient is taken in the postural training "
      "step: 'end' = the posture the recalled move leads to (theta + recalled dtheta; damps the stored "
      "null-space motion, docs/learning.md), 'start' = the context posture, as in the seed's try2lern.c", "",
      choices=("end", "start")),
    P("postural_projection", "none", "str", "how the postural training step ranks under the hand: 'none' = the "
      "seed's step, unprojected; 'nullspace' = projected into the hand's null space over the joints the stops leave "
      "free (a joint on a stop that the step would push further out takes no part), the null-space methods' "
      "ranking; 'graded' = the projected step plus the rest of the seed's step in the proportion of the step "
      "that lies in that null space, so a posture the hand can still improve is pulled as the seed pulls it and "
      "one held against the hand task gives way (docs/learning.md, 'The primary task first')", "",
      choices=("none", "nullspace", "graded")),
    P("postural_null_ratio", 0.0, "float", "largest posture-only (hand null-space) motion a stored move may carry, "
      "as a multiple of the joint motion that moves its hand (the minimum-norm part): a posture far from the "
      "constraint (held off it by the stops along an earlier line) returns to it over several steps, as a "
      "null-space controller's gain makes it, instead of one stored move snapping the arm across; 0 = unbounded, "
      "as the seed (docs/learning.md, 'The primary task first')", "", 0.0, 1e6, change=Change.RUNTIME),
    P("postural_step_max_deg", 1e6, "float", "per-joint bound on one postural constraint step (the seed sets "
      "none)", "deg", 1e-6, 1e6),
    # --- AGC, critics, heuristics (sections 2.4.3, 3.2, 4.8.12) -------------------------
    P("step_length", 1.0, "float", "nominal hand step (the seed's unit step)", "lu", 1e-6, 1e6, change=Change.RUNTIME),
    P("line_lookahead", 0.0, "float", "each step aims at the point this far ahead of the hand's foot on the straight "
      "line from the segment's start to the target (the target once that is nearer): a hand that left the "
      "line is steered back onto it (pure pursuit); 0 = aim at the target from wherever the hand is, as the "
      "seed does", "lu", 0.0, 1e6, change=Change.RUNTIME),
    P("line_guard", 0.0, "float", "a step whose hand is farther than this from the straight line from the "
      "segment's start to the target is the guard's move toward the aim point on the line (a heuristic using the "
      "arm's model, code 14, trained like any executed move), where that move, simulated from the posture at hand, "
      "finishes the segment; released for the rest of a segment that stalls or that the guard cannot bring "
      "nearer the line (docs/learning.md, 'The primary task first', change 11); 0 = never, as the seed", "lu",
      0.0, 1e6, change=Change.RUNTIME),
    P("arrival_goals", False, "bool", "at a segment's start the line is followed on the arm's model from the "
      "posture at hand and from other postures on its start (a check using the arm's model, as the line guard's); "
      "where another start posture follows it with a clearly smaller postural error (the stops may leave the line "
      "no other way on) that posture becomes the start's arrival goal, and the postural training of the segments "
      "that end there heads for it, the more the nearer the hand is to their target (learned, not executed: the "
      "LTM's own moves come to arrive in it); a goal is kept only if the arrivals reach it and the segments to and "
      "from its point cost less with it than with it suspended (core/arrivals.py; docs/learning.md, change 15); "
      "off = as the seed", "", change=Change.RUNTIME),
    P("arrival_settle", 0, "int", "with arrival_goals: a segment that starts at a point whose goal the "
      "arrivals have not reached yet first moves into it by self-motion, the hand held on the start (steps "
      "using the arm's model, code 16, counted as heuristic steps, measured and not trained, not counted "
      "against max_steps_per_segment), at most this many steps, only while they come nearer the goal, on "
      "the first two segments from the point at most and within the point's first 7 visits; the LTM's own arrivals are taught to arrive there as before (docs/learning.md, change 16); 0 = never, as the "
      "seed", "steps", 0, 100000, change=Change.RUNTIME),
    P("line_vias", False, "bool", "a line whose segments stall (3 of its last 5 took a stall detour or a "
      "reconfiguration, or failed; after its first 20) is followed on the arm's model from the posture at the "
      "next segment's start (a check using the arm's model, as the line guard's); where the straight line fails "
      "there and two straight legs through a point beside it are followed (the nearest such point found, at "
      "most 0.3 of the line's length off it), the line's segments go through that via, each leg learned by the LTM like any "
      "line; a via is kept only if the line's segments cost less with it (the hand's distance off the line "
      "counted) than before, looked for again nearer the line, and dropped when the straight line costs less "
      "again (core/vias.py; docs/learning.md, change 17); off = as the seed", "", change=Change.RUNTIME),
    P("detour_damping", 0.0, "float", "the line guard's move: > 0 = the posture-optimal hand step "
      "(constraints.posture_optimal_step: the posture held as well as the stops allow, this damping on the "
      "joint motion), 0 = the stall detour's (the DLS comparator's) move", "", 0.0, 1e6, change=Change.RUNTIME),
    P("stall_steps", 0, "int", "after this many steps of a segment without bringing the hand nearer the target "
      "(by a tenth of a step) the planner detours: it aims at the target itself and takes the DLS comparator's "
      "move (the stop-aware resolved-rate step with the posture and a pull toward mid-range in its null space: a "
      "heuristic using the arm's model, counted as a heuristic step, code 14, and trained like any executed "
      "move) until the hand is nearer than ever before in the segment; after twice as many steps without "
      "progress the segment moves straight in joint space to a posture on the target (code 15) to its end, so "
      "a reachable target is always reached "
      "(docs/learning.md, 'The primary task first', changes 10 and 12); 0 = never, as the seed", "steps", 0, 100000,
      change=Change.RUNTIME),
    P("agc_threshold_deg", 0.1, "float", "per-joint recall size below which the LTM holds no data here "
      "(sum |dtheta| < n * threshold -> code 9)", "deg", 0.0, 90.0, arm_ini="agc_threshold", change=Change.RUNTIME),
    P("agc_low", 0.8, "float", "AGC accepts a predicted hand step of at least this many step lengths", "", 0.01, 10.0,
      change=Change.RUNTIME),
    P("agc_high", 1.2, "float", "AGC accepts a predicted hand step of at most this many step lengths", "", 0.01, 10.0,
      change=Change.RUNTIME),
    P("agc_iterations", 5, "int", "AGC rescaling tries before a suggestion is abandoned (code 8)", "", 1, 100,
      change=Change.RUNTIME),
    P("agc_max_gain", 1e9, "float", "largest factor the AGC may scale a heuristic suggestion by (the seed "
      "sets no limit)", "", 1.0, 1e9, change=Change.RUNTIME),
    P("agc_max_gain_ltm", 0.0, "float", "largest factor the AGC may scale a well-trained LTM recall by; a "
      "recall that needs more is not trusted (code 10) and a heuristic is tried. Every executed move is "
      "trained back, so an amplified recall amplifies its own null-space content, the more of it the "
      "more joints (docs/learning.md). 0 = max(1.5, 1 + 6 / (n - 1)) (3 joints: 4, 9: 1.75, 13 and "
      "more: 1.5); 1e9 = the seed's unlimited gain", "", 0.0, 1e9),
    P("agc_max_gain_range", 0.0, "float", "a trusted recall that needs more gain than agc_max_gain_ltm is "
      "scaled on its hand-moving part alone, by at most this factor (the part that leaves the hand still "
      "stays as recalled, so nothing the bound guards against is amplified), instead of being refused "
      "(code 10); 0 (or not above agc_max_gain_ltm) = refused", "", 0.0, 1e9, change=Change.RUNTIME),
    P("agc_trust_count", 8.0, "float", "mean training count of a context's cells from which its LTM recall is "
      "bounded by agc_max_gain_ltm and counts as data whatever its size (fainter, less trained recalls may "
      "be scaled up to agc_max_gain, and below n * agc_threshold_deg count as no data, as in the seed)",
      "", 0.0, 1e9),
    P("max_step_deg", 2.0, "float", "largest per-joint change a heuristic suggests", "deg", 1e-6, 90.0,
      arm_ini="max_step", change=Change.RUNTIME),
    P("heuristic_mode", 6, "int", "a-priori heuristic: 6 = Berkinblitt synergy, 0 = random flailing, "
      "1-5 = the seed's structured random modes", "", choices=(0, 1, 2, 3, 4, 5, 6), arm_ini="heuristic mode",
      change=Change.RUNTIME),
    P("fallback_heuristic_mode", 0, "int", "heuristic used after the first suggestion of a step fails", "",
      choices=(0, 1, 2, 3, 4, 5, 6), change=Change.RUNTIME),
    P("heuristic_tries", 50, "int", "suggestions tried per step before the step is given up", "", 1, 100000,
      change=Change.RUNTIME),
    P("phi_0_deg", 0.0, "float", "inner angle of the critics' allowed cone (ARM.INI stores cos(phi_0))", "deg", 0.0,
      180.0, arm_ini="phi_0", change=Change.RUNTIME),
    P("phi_90_deg", 90.0, "float", "outer angle of the critics' allowed cone; 90 never lets the hand-target "
      "distance grow (ARM.INI stores cos(phi_90))", "deg", 0.0, 180.0, arm_ini="phi_90", change=Change.RUNTIME),
    P("heuristic_posture", True, "bool", "add eq. 4.7's postural step to every heuristic suggestion (the seed's "
      "heuristics ignore the posture)", ""),
    P("escape_phi_90_deg", 180.0, "float", "when no suggestion fits the allowed cone (code 7), the fallback "
      "heuristic is tried once more with the outer angle widened to this (counted as code 13 when "
      "such an escape move is taken); <= phi_90 turns the escape off (the seed has none)", "deg", 0.0, 180.0),
    P("noise", 0.0, "float", "variance of the uniform white noise added to the critics' dot product, as a "
      "fraction of cos(phi_0) - cos(phi_90) (section 4.8.12)", "", 0.0, 10.0, arm_ini="noise", change=Change.RUNTIME),
    P("no_adaptive_critic", False, "bool", "disable the training critic on LTM moves (ARM.INI's 'no_adaptive "
      "critic'; which forward model the critics use is adaptive_critic's choice)", "",
      arm_ini="no_adaptive critic", change=Change.RUNTIME),
    # --- the adaptive critic (section 6.3.1, Fig. 6.1; docs/adaptive_critic.md) ------------------
    P("adaptive_critic", False, "bool", "false = the critics and the AGC predict a move's hand step with the "
      "analytic forward model (the link lengths), as the seed's experiments did; true = with a learned forward "
      "model CMAC (posture -> hand Jacobian, trained after every executed step on what the arm did) whose cone is "
      "widened by a confidence CMAC, phi_90adj = 180 - sigma * 180 + sigma * phi_90 (section 6.3.1); the planner "
      "then reads no link lengths, and the keys that need them (stall_steps, line_guard, arrival_goals, "
      "arrival_settle, line_vias, postural_projection, postural_null_ratio, agc_max_gain_range, obstacles) are refused. "
      "Independent of no_adaptive_critic, which turns the training critic off", "", change=Change.READ_ONLY),
    P("critic_general", 64, "int", "the adaptive critic's generalization (cells per receptive field) of its "
      "forward model and confidence CMACs, over the posture with the LTM's joint quantization", "cells", 1, 4096,
      change=Change.READ_ONLY),
    P("critic_eta", 0.5, "float", "the adaptive critic's forward model learning rate (toward the Jacobian that "
      "predicts the executed step exactly)", "", 1e-6, 1.0, change=Change.RUNTIME),
    P("confidence_eta", 0.1, "float", "the adaptive critic's confidence learning rate (toward max(0, 1 - |prediction "
      "error| / |hand step|); the seed leaves the measure open)", "", 1e-6, 1.0, change=Change.RUNTIME),
    P("critic_max_gain", 4.0, "float", "with adaptive_critic: a move the AGC would scale by more than this on the "
      "learned forward model is taken at this gain instead of refused (a young model underestimates hand steps; "
      "refusing them, the arm would execute nothing and the model never learn); measured 2, 4, 10 on the shipped "
      "arms, docs/adaptive_critic.md", "", 1.0, 1e9, change=Change.RUNTIME),
    P("teacher", 0, "int", "training context: 0 = observed (direct inverse), 1 = desired, 2 = both, 3 = the "
      "observed hand displacement itself, not its direction (endpoint control: only with dontnormalize)", "",
      choices=(0, 1, 2, 3), arm_ini="teacher", change=Change.RUNTIME),
    P("dontnormalize", False, "bool", "true = endpoint control (Appendix F; the seed's section 6.3.2 calls it "
      "future work): the hand part of every LTM context is the hand displacement (lu) instead of its direction, "
      "the desired one toward the aim point and at most a hand step long (so the last step ends on the target), "
      "and the LTM's recall is executed as recalled, not scaled to a hand step (the critics still judge its "
      "direction; a recall predicted longer than agc_high hand steps is refused); needs teacher: 3 (its training "
      "context), docs/learning.md", "", arm_ini="dontnormalize", change=Change.READ_ONLY),
    P("dontretrain", False, "bool", "true = the LTM is not retrained: a step is learned only at a context where "
      "the LTM has no data yet (its recall fails the AGC's no-data test), as if the inhibitor were 1 wherever "
      "something was learned (the seed's F3 key); the postural training then stops where a path was first "
      "learned. A step not learned for it counts as code 18", "", arm_ini="dontretrain", change=Change.RUNTIME),
    P("nodot", True, "bool", "false = the joint-space dot-product retraining heuristic (the seed's "
      "TryToLearn() test, code 3): at a context where the LTM has data, a step whose joint change points "
      "against the stored move (dot product < 0) is not learned, so an exploring heuristic step does not "
      "unlearn a stored move; true (the seed's ARM.INI) = every step is learned", "", arm_ini="nodot",
      change=Change.RUNTIME),
    # --- task / experiment ---------------------------------------------------------------
    P("acura", 1.0, "float", "target radius: a segment ends when the hand is this close", "lu", 1e-6, 1e6,
      arm_ini="acura", change=Change.RUNTIME),
    P("max_passes", 1000, "int", "path segments to execute", "segments", 1, 10**8, arm_ini="max_passes"),
    P("practices", 1, "int", "times each path segment is executed before the next", "", 1, 10**6, arm_ini="practices"),
    P("restart_mode", 1, "int", "1 = chained trajectories, 0 = sequential (radial) reaching from home", "",
      choices=(0, 1), arm_ini="restart_mode"),
    P("home_after_failure", True, "bool", "a segment that ends without reaching its target (timeout) leaves the "
      "arm where it got stuck; the next segment then starts from the home posture (a recovery; the seed has "
      "none, and a chained run that got stuck in a kinked posture stayed stuck)", ""),
    P("target_mode", 0, "int", "0 = all targets at once; k > 0 = start with one target and add one every "
      "k segments", "segments", 0, 10**6, arm_ini="target_mode"),
    P("targets", [[0.0, 25.0]], "point_list", "hand-space targets in visiting order", "lu", arm_ini="xtgt/ytgt"),
    P("target_file_name", "", "str", "file of targets (one 'x y' per line); overrides targets", "",
      arm_ini="target_file_name"),
    P("wander", 0.0, "float", "random displacement of a target each time it becomes active "
      "(non-repetitive trajectories, section 4.8.11); 0 = off", "lu", 0.0, 1e6),
    P("max_steps_per_segment", 300, "int", "steps after which a segment is abandoned as failed", "", 1, 10**7,
      change=Change.RUNTIME),
    # --- obstacles (section 5.3: R-CMAC retina + K-CMAC constraint field) ----------------
    P("obstacles", [], "points", "exterior obstacle centres presented to the R-CMAC retina (the seed's "
      "mouse-placed obstacles); empty = none", "lu"),
    P("obstacle_radius", 1.0, "float", "radius of an obstacle (contact sensing, clearance metric, markers)", "lu",
      0.0, 1e6),
    P("obstacle_onset", 0, "int", "path segment at which the obstacles are presented (0 = from the start)",
      "segments", 0, 10**8),
    P("retina_general", 64, "int", "R-CMAC generalization", "cells", 1, 4096, change=Change.READ_ONLY),
    P("retina_quantization", 0.125, "float", "R-CMAC codon width (the seed: 1 screen pixel at 8 px/lu)", "lu", 1e-6,
      1e6, change=Change.READ_ONLY),
    P("retina_memsize", 10000, "int", "R-CMAC memory size (half the LTM in the seed)", "vectors", 1, 1 << 28,
      change=Change.READ_ONLY),
    P("retina_threshold", 0.5, "float", "R-CMAC response above which an elbow is near an obstacle", "", 0.0, 1.0),
    P("k_gain", 0.1, "float", "K change per unit retina response, applied as (+1, -1, +1) around the joint "
      "(AdjustKVector: 10 in units of 1/100)", "", 0.0, 10.0),
    # --- ARTFORMS-1 (sections 3.3-3.4, Fig. 3.2; docs/artforms1.md) ------------------------
    P("dontinhibit", True, "bool", "true = don't build ARTFORMS-1's distributed plasticity CMAC (the inhibitor, "
      "section 3.3.1.1), as the seed's ARM.INI ships; false = the inhibitor is trained at every trained step's "
      "input toward 1.0 at inhibitor_eta and toward 0.0 at rate 1.0 when SLAP (a link inside a presented "
      "obstacle) is active, and the LTM learns at rate 1 - its output there instead of eta (habituation)", "",
      arm_ini="dontinhibit", change=Change.READ_ONLY),
    P("inhibitor_general", 32, "int", "the inhibitor's generalization C_inh (cells per receptive field); the seed "
      "argues for C_inh < C (section 3.3.1.2: regions visited only through the LTM's generalization stay "
      "plastic longer) and gives no value: half the seed's C = 64", "cells", 1, 4096, change=Change.READ_ONLY),
    P("inhibitor_eta", 0.05, "float", "the inhibitor's learning rate toward 1.0 outside SLAP: the larger, the "
      "sooner trajectories habituate (freeze); the seed: 'small' (section 3.3.1.1), no value", "", 1e-6, 1.0,
      change=Change.RUNTIME),
    P("dontrepel", True, "bool", "true = don't build ARTFORMS-1's reinforcement CMAC (the repeller STM, "
      "section 3.4), as the seed's ARM.INI ships; false = on SLAP the step's move, negated, is trained into the "
      "repeller at its input at rate 1.0, at every other trained step it decays toward zero at repeller_decay, "
      "and its output is added to the LTM's recall and to the LTM's training exemplar", "",
      arm_ini="dontrepel", change=Change.READ_ONLY),
    P("repeller_general", 64, "int", "the repeller's generalization C_stm (the seed: it sets how far a SLAP "
      "deflects trajectories, section 3.4.7; same as the seed's C = 64)", "cells", 1, 4096,
      change=Change.READ_ONLY),
    P("repeller_decay", 0.1, "float", "the repeller's learning rate toward the zero vector at every trained step "
      "outside SLAP (the STM's decay; the seed's example: 'about 0.1', section 3.4.4)", "", 0.0, 1.0,
      change=Change.RUNTIME),
    P("seed", 0, "int", "the run's one random seed: the planner's random heuristics and critic noise, the "
      "wandering of targets, and the CMAC hash tables unless cmac_seed is given; equal seeds give bit-identical "
      "in-process runs", "", 0, 2**63 - 1),
    P("draw_at_target", True, "bool", "write arm-posture plots at the targets (first and last pass)", "",
      arm_ini="draw_at_target"),
    P("memory_file", "", "str", "CMAC memory to load at start and save to (the seed's cmac_name)", "",
      arm_ini="cmac_name"),
))
SCHEMA_BY_NAME: dict[str, ParamSpec] = {p.name: p for p in SCHEMA}

# ARM.INI parameters deliberately absent, with why (shown by `artforms params`).
NOT_APPLICABLE: dict[str, str] = {
    "cmac_id, constrainer_id, inhibitor_id, repeller_id, retina_id": "UNH_CMAC TSR handles; memories are objects",
    "dontask, dont_show, pause_arm, sounds, scale_factor, script_file": "DOS console/screen options",
    "real_robot, smooth": "SCORBOT serial link; a real arm replaces the servo_sim node instead",
    "record, playback": "runs are recorded to MCAP by `artforms run`; `artforms playback` trains from bags",
}


class Config(dict):
    """A validated parameter set: every schema name present, values canonical. Read with
    ``cfg["name"]`` or ``cfg.name``."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e

    @property
    def n(self) -> int:
        return int(self["num_joints"])


def _defaults_for(n: int) -> dict[str, Any]:
    d = {p.name: p.default for p in SCHEMA}
    d["num_joints"] = n
    if n != 3:  # the list defaults are the seed's 3-joint values; scale them to n joints
        d["linkages"] = [10.0] * n
        d["home_posture_deg"] = [90.0] + [150.0] * (n - 1)
        d["min_joints_deg"] = [10.0] * n
        d["max_joints_deg"] = [210.0] * n
        d["kv"] = [1.0] * (n - 1)
        d["joint_directions"] = [1.0] * n
        d["joint_offsets_deg"] = [0.0] * n
    return d


#: the configuration keys that run the seed's own rules where the defaults or the configuration rule
#: (arm_config.derived_config, `artforms config`) differ (docs/learning.md)
SEED_RULES: dict[str, Any] = {"postural_target": "start", "agc_max_gain_ltm": 1.0e9, "agc_trust_count": 1.0e9,
                              "heuristic_posture": False, "escape_phi_90_deg": 0.0, "home_after_failure": False,
                              "postural_projection": "none", "line_lookahead": 0.0,
                              "postural_null_ratio": 0.0, "stall_steps": 0, "line_guard": 0.0,
                              "detour_damping": 0.0, "agc_max_gain_range": 0.0,
                              "arrival_goals": False, "arrival_settle": 0, "line_vias": False}


#: the planner's CMAC arrays may take at most this many bytes (and at most half the RAM)
MEMORY_BUDGET_BYTES = 2 << 30


def _physical_memory() -> int | None:
    import os

    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def planner_memory_bytes(cfg: Mapping[str, Any]) -> int:
    """Bytes of the planner's CMAC arrays (LTM, K-CMAC, retina and, when built, ARTFORMS-1's inhibitor
    and repeller: float64 weights per output, uint32 counts, uint8 bitmap per vector) for a
    configuration."""
    n = int(cfg["num_joints"])
    per = lambda outputs: 8 * outputs + 4 + 1   # noqa: E731
    a1 = (0 if cfg["dontinhibit"] else per(1)) + (0 if cfg["dontrepel"] else per(n))   # ARTFORMS-1's layers
    ac = per(2 * n) + per(1) if cfg.get("adaptive_critic") else 0   # the adaptive critic's two CMACs
    return int(cfg["memsize"]) * (per(n) + per(n - 1) + a1 + ac) + int(cfg["retina_memsize"]) * per(1)


def make_config(values: Mapping[str, Any] | None = None, *, source: str = "configuration") -> Config:
    """Validate ``values`` (missing keys take defaults) and return a Config."""
    values = dict(values or {})
    unknown = sorted(set(values) - set(SCHEMA_BY_NAME))
    if unknown:
        close = {u: [p for p in SCHEMA_BY_NAME if p.split("_")[0] == u.split("_")[0]][:3] for u in unknown}
        raise ConfigError(f"unknown parameter(s) {unknown} in {source}; known parameters are listed by "
                          f"`artforms params` (similar names: {close})")
    ks = values.get("kv_schedule")
    if isinstance(ks, (list, tuple)) and ks and all(isinstance(r, (list, tuple)) for r in ks):
        values["kv_schedule"] = [x for row in ks for x in row]   # rows [[segment, k...], ...] -> flat
    if "num_joints" not in values and isinstance(values.get("linkages"), (list, tuple)):
        values["num_joints"] = len(values["linkages"])      # the count is implied by the links
    n = coerce(SCHEMA_BY_NAME["num_joints"], values.get("num_joints", 3))
    cfg = _defaults_for(n)
    for k, v in values.items():
        cfg[k] = coerce(SCHEMA_BY_NAME[k], v)
    for p in SCHEMA:
        if p.length is not None:
            want = n if p.length == "n" else n - 1
            if len(cfg[p.name]) != want:
                raise ConfigError(f"parameter '{p.name}' has {len(cfg[p.name])} entries but num_joints = {n} "
                                  f"needs {want} ({p.description})")
    lo, hi = cfg["min_joints_deg"], cfg["max_joints_deg"]
    for i, (a, b) in enumerate(zip(lo, hi)):
        if a >= b:
            raise ConfigError(f"min_joints_deg[{i}] = {a} must be below max_joints_deg[{i}] = {b}")
    for i, (a, h, b) in enumerate(zip(lo, cfg["home_posture_deg"], hi)):
        if not a <= h <= b:
            raise ConfigError(f"home_posture_deg[{i}] = {h} lies outside the joint stops [{a}, {b}] deg "
                              f"(min_joints_deg / max_joints_deg); put the home posture inside the stops")
    bad = [d for d in cfg["joint_directions"] if d not in (1.0, -1.0)]
    if bad:
        raise ConfigError(f"joint_directions must hold +1 or -1 per joint, got {cfg['joint_directions']}")
    need = planner_memory_bytes(cfg)
    ram = _physical_memory()
    budget = min(MEMORY_BUDGET_BYTES, ram // 2) if ram else MEMORY_BUDGET_BYTES
    if need > budget:
        raise ConfigError(f"memsize = {cfg['memsize']} (retina_memsize {cfg['retina_memsize']}) would need "
                          f"{need / 2**30:.2f} GiB for the planner's CMAC arrays, more than the "
                          f"{budget / 2**30:.2f} GiB allowed ({'half the RAM, ' if ram else ''}at most "
                          f"{MEMORY_BUDGET_BYTES >> 30} GiB); the seed used 20000-44000 vectors")
    if cfg["agc_low"] >= cfg["agc_high"]:
        raise ConfigError(f"agc_low ({cfg['agc_low']}) must be below agc_high ({cfg['agc_high']})")
    if cfg["phi_0_deg"] > cfg["phi_90_deg"]:
        raise ConfigError(f"phi_0_deg ({cfg['phi_0_deg']}) must not exceed phi_90_deg ({cfg['phi_90_deg']})")
    if cfg["target_file_name"]:
        cfg["targets"] = read_target_file(cfg["target_file_name"])
    if "cmac_seed" not in values:
        cfg["cmac_seed"] = cfg["seed"] % 2**31
    _check_kv_schedule(cfg)
    _check_adaptive_critic(cfg)
    _check_endpoint(cfg)
    return Config(cfg)


#: the keys whose planner parts use the arm's model (the link lengths) outside the critics and the
#: AGC, which the adaptive critic does not replace: each with its off value and what needs the links
MODEL_KEYS: tuple[tuple[str, Any, str], ...] = (
    ("stall_steps", 0, "the stall detour (a resolved-rate step) and the reconfiguration (a posture search) use the "
     "Jacobian and forward kinematics"),
    ("line_guard", 0.0, "the line guard follows the line on the arm's model before it takes over"),
    ("arrival_goals", False, "the arrival check follows each line on the arm's model"),
    ("arrival_settle", 0, "settling holds the hand by least-squares corrections on the arm's model"),
    ("line_vias", False, "the via search follows each leg on the arm's model"),
    ("postural_projection", "none", "the postural training step is projected with the Jacobian"),
    ("postural_null_ratio", 0.0, "the null-space bound of a stored move uses the Jacobian"),
    ("agc_max_gain_range", 0.0, "the range AGC splits a recall with the Jacobian"),
    ("obstacles", [], "the retina and the clearance need the elbows' positions"),
)


def _check_endpoint(cfg: dict[str, Any]) -> None:
    """Endpoint control is one mode: dontnormalize's contexts are learned at teacher 3's context."""
    if cfg["dontnormalize"] and cfg["teacher"] != 3:
        raise ConfigError(f"dontnormalize: true (endpoint control) learns at the observed hand displacement, "
                          f"teacher 3, but teacher = {cfg['teacher']} learns at unit directions; set teacher: 3")
    if cfg["teacher"] == 3 and not cfg["dontnormalize"]:
        raise ConfigError("teacher: 3 learns at the hand displacement of endpoint control, but dontnormalize is "
                          "false (the LTM is asked with unit directions); set dontnormalize: true, or teacher 0-2")


def _check_adaptive_critic(cfg: dict[str, Any]) -> None:
    """With adaptive_critic the planner reads no link lengths: refuse the keys that need them."""
    if not cfg["adaptive_critic"]:
        return
    on = [(k, off, why) for k, off, why in MODEL_KEYS if cfg[k] != off]
    if on:
        k, off, why = on[0]
        raise ConfigError(f"adaptive_critic: true replaces the link lengths with a learned forward model, but "
                          f"{k} = {cfg[k]!r} needs them ({why}); set {k}: {off!r} or adaptive_critic: false"
                          + (f" (also to turn off: {', '.join(o[0] for o in on[1:])})" if len(on) > 1 else ""))


def _check_kv_schedule(cfg: dict[str, Any]) -> None:
    """kv_schedule (already flat, see make_config): rows of n numbers, segments increasing."""
    flat, n = cfg["kv_schedule"], cfg["num_joints"]
    if len(flat) % n:
        raise ConfigError(f"parameter 'kv_schedule' needs rows of {n} numbers [segment, k_2 .. k_{n}] "
                          f"(num_joints = {n}), got {len(flat)} numbers")
    segs = flat[::n]
    if any(s < 0 or s != int(s) for s in segs) or any(b <= a for a, b in zip(segs, segs[1:])):
        raise ConfigError(f"parameter 'kv_schedule': row segments must be integers >= 0, increasing; got {segs}")
    if any(abs(k) > 100 for i, k in enumerate(flat) if i % n):
        raise ConfigError("parameter 'kv_schedule': K entries must lie in [-100, 100]")


def kv_for_segment(cfg: Mapping[str, Any], segment: int) -> list[float]:
    """The K vector in force at path segment ``segment`` (0-based) under ``kv_schedule``."""
    n, flat, kv = cfg["num_joints"], cfg["kv_schedule"], list(cfg["kv"])
    for i in range(0, len(flat), n):
        if flat[i] <= segment:
            kv = flat[i + 1:i + n]
    return kv


def read_target_file(path: str | Path) -> list[list[float]]:
    """Targets file: one target per line, 'x y' or 'x, y'; '#' starts a comment."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"target_file_name {str(path)!r} does not exist (a relative name is looked for beside "
                          "the configuration file, then among the shipped target files)")
    pts: list[list[float]] = []
    for lineno, line in enumerate(read_text_file(path, "target file").splitlines(), 1):
        line = line.split("#", 1)[0].replace(",", " ").strip()
        if not line:
            continue
        parts = line.split()
        try:
            x, y = (float(s) for s in parts)
        except ValueError as e:
            raise ConfigError(f"{path}:{lineno}: expected 'x y', got {line!r}") from e
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ConfigError(f"{path}:{lineno}: target must be finite, got {line!r}")
        pts.append([x, y])
    if not pts:
        raise ConfigError(f"target file {path} holds no targets")
    return pts


def read_text_file(path: str | Path, what: str = "file") -> str:
    """The text of a user file (UTF-8), or a one-line ConfigError naming the file and the problem."""
    p = Path(path)
    try:
        return p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {p}: not UTF-8 text (byte 0x{e.object[e.start]:02x} at offset {e.start}); "
                          f"save it as UTF-8") from None
    except OSError as e:
        raise ConfigError(f"{what} {p}: cannot be read ({e.strerror or e})") from None


def _extract_params(doc: Any, path: str) -> dict[str, Any]:
    empty = ConfigError(f"configuration file {path} is empty (no parameters); give at least one parameter, "
                        f"e.g. 'artforms: {{num_joints: 3}}', or leave the file out to use the defaults")
    if doc is None or doc == {}:
        raise empty
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping of parameters, got {type(doc).__name__}")
    if "artforms" in doc and (doc["artforms"] is None or doc["artforms"] == {}):
        raise empty
    if "artforms" in doc and isinstance(doc["artforms"], dict):
        return dict(doc["artforms"])
    # ROS parameter-file form: {node_or_/**: {ros__parameters: {...}}}; merge every node's set
    if doc and all(isinstance(v, dict) and "ros__parameters" in v for v in doc.values()):
        merged: dict[str, Any] = {}
        for v in doc.values():
            merged.update(v["ros__parameters"])
        return merged
    return dict(doc)


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Config:
    """Load and validate a YAML configuration; ``overrides`` win over the file."""
    values: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"configuration file {str(p)!r} does not exist")
        text = read_text_file(p, "configuration file")
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise ConfigError(f"configuration file {p}: not valid YAML ({' '.join(str(e).split())})") from None
        values = _extract_params(doc, str(p))
        tf = values.get("target_file_name")
        if isinstance(tf, str) and tf and not Path(tf).is_absolute():
            values["target_file_name"] = str(find_target_file(tf, p.parent))
    values.update(overrides or {})
    cfg = make_config(values, source=str(path) if path else "overrides")
    cfg.task_source = None if values.get("targets") or values.get("target_file_name") or path is None else str(path)
    return cfg


def require_targets(cfg: Config, what: str) -> None:
    """Refuse (ConfigError) to run a task from a configuration file that gives no targets: the
    schema's one default target would make any arm "converge". A node that takes its targets
    from a topic (PRIM) does not call this."""
    src = getattr(cfg, "task_source", None)
    if src:
        raise ConfigError(f"{what}: configuration file {src} gives no targets: add 'targets: [[x, y], ...]' (lu) or "
                          "'target_file_name: FILE' (one 'x y' per line), or let `artforms config --targets K` "
                          "draw K reachable ones for the arm")


def find_target_file(name: str, beside: Path) -> Path:
    """A relative target file of a configuration: beside the configuration file, else among the
    shipped ones (``targets_8.tgt``); the path beside the file when neither has it (the error
    then names both places)."""
    from artforms_ros.core.paths import share_dirs

    here = (beside / name).resolve()
    if here.is_file():
        return here
    for d in share_dirs():
        cand = d / "config" / name
        if cand.is_file():
            return cand.resolve()
    return here


def parameters_markdown() -> Iterable[str]:
    """The parameter table as Markdown (docs/parameters.md is generated from this)."""
    yield ("At run time (`artforms param NODE NAME VALUE`, or `ros2 param set` where the node's `control_sources` "
           "admit it): *changeable* parameters are taken by `artforms_prim` while it runs "
           "(the other nodes read the configuration at start-up and refuse changes, with the reason); "
           "*read-only* ones are declared read-only (they shape the memories or the joint mapping); the rest are "
           "refused with the reason: restart the node with the new value.")
    yield ""
    yield from markdown_rows(SCHEMA, arm_ini=True)
    yield ""
    yield "ARM.INI parameters that do not apply:"
    yield ""
    for k, why in NOT_APPLICABLE.items():
        yield f"- `{k}`: {why}"


def describe_parameters() -> Iterable[str]:
    """Lines documenting every parameter (for `artforms params` and the README)."""
    yield from map(describe_line, SCHEMA)
    yield ""
    yield "ARM.INI parameters not applicable here:"
    for k, why in NOT_APPLICABLE.items():
        yield f"  {k}: {why}"
