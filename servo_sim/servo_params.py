"""SERVO's name and own parameters (plant, clock, settling, dynamics, gains, CMAC feedforward), beside servo_node.py."""

from __future__ import annotations

from artforms_ros.ros.command_sources import COMMAND_SOURCES_PARAM, CONTROL_SOURCES_PARAM
from artforms_ros.core.params import Change, ParamSpec as P, spec_table

NODE_NAME = "servo_sim"
PARAMS: tuple[P, ...] = spec_table((
    # -- the plant and its clock
    P("plant", "dynamic", "str", "arm model: 'dynamic' (rigid-body dynamics driven by PD + CMAC feedforward "
      "at 1 kHz) or 'kinematic' (moves to each command at once; fast tests, comparisons)",
      choices=("dynamic", "kinematic"), change=Change.READ_ONLY),
    P("real_time_factor", 0.0, "float", "simulated seconds per wall second: 1 = wall clock, > 1 faster, "
      "0 = event-driven (each command is simulated until the arm settles, as fast as the hierarchy steps); "
      "dynamic plant only", "", 0.0, 1000.0, change=Change.READ_ONLY),
    P("publish_clock", False, "bool", "publish /clock (the simulated time, also in the joint_states stamps) "
      "when real_time_factor != 1; off: stamps are the node's clock and there is no /clock (one clock per "
      "domain: turn it on for one arm at most)", change=Change.READ_ONLY),
    P("step_time", 0.15, "float", "interpolation time from the current desired state to a new command "
      "(quintic, ending at rest); also scales the feedforward CMAC's velocity/acceleration fields", "s", 0.002,
      10.0, change=Change.READ_ONLY),
    P("settle_tolerance_deg", 0.0005, "float", "a command is reached (settled) when its interpolation has "
      "ended and every joint is this close to it ...", "deg", 1e-6, 90.0, change=Change.RUNTIME),
    P("settle_velocity", 1e-3, "float", "... and slower than this", "rad/s", 1e-6, 1e3, change=Change.RUNTIME),
    P("rest_tolerance_deg", 0.01, "float", "... or, once every joint is within this of the command, when "
      "rest_time more did not settle it (at rest: pressed on a joint stop, ringing at the 0.001-deg level)",
      "deg", 1e-6, 90.0, change=Change.RUNTIME),
    P("rest_time", 0.1, "float", "see rest_tolerance_deg", "s", 0.0, 60.0, change=Change.RUNTIME),
    P("settle_timeout", 2.0, "float", "give up waiting for the arm to settle on a command this much simulated "
      "time after its interpolation ended (event-driven mode: bounds the time simulated per command)", "s", 0.001,
      600.0, change=Change.RUNTIME),
    P("max_joint_velocity", 1.0, "float", "peak joint speed of the interpolation: a command is interpolated "
      "over max(step_time, 1.875 x its largest joint change / max_joint_velocity); 0 = always step_time", "rad/s",
      0.0, 1e3, change=Change.RUNTIME),
    P("command_timeout", 0.1, "float", "watchdog: no joint_command for this long after the last command was "
      "executed (settled or settle_timeout) -> hold the current posture, reported; wall time when "
      "real_time_factor = 0, simulated time otherwise", "s", 0.001, 3600.0, change=Change.RUNTIME),
    P("rate_limit_deg", 0.0, "float", "largest joint change executed per command (0 = none)", "deg", 0.0, 360.0,
      change=Change.RUNTIME),
    P("command_margin_deg", 10.0, "float", "a joint_command beyond a joint stop by at most this is clamped "
      "onto it, by more (e.g. a forged 1e308) refused: counted, logged, posture held", "deg", 0.0, 360.0),
    COMMAND_SOURCES_PARAM,
    P("publish_rate", 50.0, "float", "periodic joint_states/hand_position (besides the one after each "
      "executed command): late joiners, stale commands, motion while running against the clock", "Hz", 0.0,
      1000.0, change=Change.READ_ONLY),
    P("link_radius", 0.0, "float", "thickness of the links for contact detection", "lu", 0.0, 1e6),
    P("contact_period", 0.02, "float", "contact is published at most this often", "s", 0.0, 3600.0,
      change=Change.RUNTIME),
    # -- dynamics (plant 'dynamic')
    P("link_masses", [], "float_list", "mass of each link (empty: mass_per_length x link length)", "kg",
      change=Change.READ_ONLY),
    P("mass_per_length", 0.1, "float", "link mass per unit length when link_masses is empty", "kg/lu", 1e-9, 1e9,
      change=Change.READ_ONLY),
    P("link_model", "rod", "str", "mass distribution: uniform rod or point mass at the link's end",
      choices=("rod", "point"), change=Change.READ_ONLY),
    P("friction", [], "float_list", "viscous joint friction, one value or one per joint (empty: 0.5 /s x "
      "each joint's inertia M_jj at the home posture)", "N lu s/rad", change=Change.READ_ONLY),
    P("torque_limits", [], "float_list", "joint torque limits, one value or one per joint (empty: 300 "
      "rad/s^2 x M_jj at home + the largest gravity torque on the joint)", "N lu", change=Change.READ_ONLY),
    P("gravity", 0.0, "float", "gravity along -y (0: the arm moves in a horizontal plane)", "lu/s^2", -1e6, 1e6,
      change=Change.READ_ONLY),
    # -- controller
    P("bandwidth_hz", 16.0, "float", "PD bandwidth when kp/kd are empty (fixed gains Kp = w^2 M(home), "
      "Kd = 2 damping w M(home) for gain_mode 'coupled')", "Hz", 0.01, 100.0, change=Change.READ_ONLY),
    P("damping", 1.0, "float", "PD damping ratio when kp/kd are empty", "", 0.01, 10.0, change=Change.READ_ONLY),
    P("gain_mode", "coupled", "str", "gain matrices from the inertia at home ('coupled') or per-joint "
      "effective inertia ('decoupled')", choices=("coupled", "decoupled"), change=Change.READ_ONLY),
    P("gain_schedule", True, "bool", "derive the PD gains (bandwidth_hz, damping, gain_mode) from the inertia "
      "at the posture each command starts from, so every mode keeps its bandwidth across the workspace (fixed "
      "while a command runs); false: the gains of the home posture throughout, whose slow modes the "
      "feedforward's integral action destabilises on long chains far from home (9-joint config)",
      change=Change.READ_ONLY),
    P("kp", [], "float_list", "explicit proportional gains, one value or one per joint (with kd; empty: "
      "from bandwidth_hz)", "N lu/rad", change=Change.READ_ONLY),
    P("kd", [], "float_list", "explicit derivative gains, one value or one per joint (with kp)", "N lu s/rad",
      change=Change.READ_ONLY),
    # -- CMAC feedforward
    P("feedforward", True, "bool", "add the CMAC inverse-dynamics torque", change=Change.RUNTIME),
    P("feedforward_learning", True, "bool", "train the CMAC (feedback-error learning) while the arm moves",
      change=Change.RUNTIME),
    P("feedforward_eta", 0.2, "float", "CMAC learning rate per 1 ms tick", "", 1e-6, 1.0, change=Change.RUNTIME),
    P("feedforward_training", "desired", "str", "training state: 'desired' (feedback-error learning) or "
      "'observed' (Miller/Glanz/Kraft)", choices=("desired", "observed"), change=Change.READ_ONLY),
    P("feedforward_generalization", 64, "int", "CMAC generalization C (overlapping layers)", "cells", 1, 4096,
      change=Change.READ_ONLY),
    P("feedforward_memory_size", 1 << 18, "int", "CMAC physical memory", "vectors", 1, 1 << 28,
      change=Change.READ_ONLY),
    P("feedforward_quantization", [], "float_list", "CMAC units per codon for (q, qd, qdd), 3 values or 3 per "
      "joint (empty: derived from step_time)", "rad, rad/s, rad/s^2", change=Change.READ_ONLY),
    P("feedforward_file", "", "str", "load the learned CMAC from this file at start if it exists (a corrupt "
      "or mismatched file stops start-up), save it atomically every autosave_period and on shutdown "
      "('' = not persisted)", change=Change.READ_ONLY),
    P("autosave_period", 30.0, "float", "save the feedforward this often (0 = only on shutdown)", "s", 0.0, 1e6,
      change=Change.RUNTIME),
    CONTROL_SOURCES_PARAM,
))
