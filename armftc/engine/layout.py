"""The engine's codes, one owner for each: what a kind number means to the kernels and
what a status code says. Every module that hands the kernels a kind, or reads a status back,
names it from here.
"""

from __future__ import annotations

#: plant kinds of the closed loop
PLANT_SIMPLIFIED, PLANT_MUJOCO = 0, 1
#: reference kinds (:func:`armftc.engine.kernels.reference`)
REF_HELIX, REF_CONSTANT = 0, 1
#: disturbance kinds (:func:`armftc.engine.kernels.disturbance`)
DIST_NONE, DIST_PAPER = 0, 1

#: status codes the plant steps and the closed loop return
ST_OK, ST_MUJOCO_WARNING, ST_NOT_POSITIVE_DEFINITE = 0, 1, 2
ST_NONFINITE_STATE, ST_NONFINITE_COMMAND, ST_TIME_BACKWARDS = 3, 4, 5
STATUS = {ST_OK: "ok", ST_MUJOCO_WARNING: "MuJoCo warning",
          ST_NOT_POSITIVE_DEFINITE: "mass matrix not positive definite",
          ST_NONFINITE_STATE: "non-finite state", ST_NONFINITE_COMMAND: "non-finite command",
          ST_TIME_BACKWARDS: "time went backwards"}


# ----------------------------------------------------------------------------- rows
#: (name, width) of a result row's columns before nu, the telemetry and the extras
#: (armftc.engine.loop.columns builds the full layout from it)
ROW_FIXED = (("t", 1), ("eta", 4), ("eta_dot", 4), ("eta_d", 4), ("eta_d_dot", 4), ("e", 4),
             ("tau_cmd", 4), ("tau_applied", 4), ("tau_disturbance", 4), ("position", 3),
             ("quat", 4), ("rpy", 3))


def _starts(fields):
    out, c = [], 0
    for _, width in fields:
        out.append(c)
        c += width
    return out + [c]


#: where each of ROW_FIXED's columns starts, and C_NU where nu starts after them
(R_T, R_ETA, R_ETA_DOT, R_ETA_D, R_ETA_D_DOT, R_E, R_TAU, R_TAU_A, R_TAU_D, R_POS, R_QUAT,
 R_RPY, C_NU) = _starts(ROW_FIXED)

#: the extra columns' offsets ``c_ext`` (-1: absent): thrust (n), thrust set-points (n),
#: achieved wrench (6), allocation scale (1), current (3), the state the controller saw (4)
X_THRUST, X_SETPOINT, X_WRENCH, X_SCALE, X_CURRENT, X_SEEN = 0, 1, 2, 3, 4, 5
X_SIZE = 6

#: the online statistics ``acc`` (ACC_SIZE,): per-axis sums of e^2 over the run and over
#: its second half, max |e|, saturated steps, sum of tau_applied^2 (4 each), max |roll| and
#: |pitch|, the last row with ||s|| above the reaching threshold, whether every ||s|| was
#: finite, the first row past the capsize angle and both angles there
ACC_SUM_E2, ACC_TAIL_E2, ACC_MAX_E, ACC_SAT, ACC_EFFORT = 0, 4, 8, 12, 16
ACC_MAX_RP, ACC_LAST_ABOVE, ACC_S_FINITE, ACC_CAPSIZE_ROW, ACC_CAPSIZE_RP = 20, 22, 23, 24, 25
ACC_SIZE = 27

#: the closed loop's scratch ``buf`` (BUF_SIZE,) as its caller reads it back: the last
#: command, applied force and disturbance (4 each, from BUF_TAU on) and the code a law
#: returned (BUF_LAW_CODE)
BUF_TAU, BUF_LAW_CODE, BUF_SIZE = 28, 60, 96


# ----------------------------------------------------------------------------- bundles
# The closed loop's arguments travel as these named tuples (numba types each field on its
# own, so a bundle costs nothing at run time); every field keeps the meaning its name says
# in armftc.engine.loop.closed_loop.
from collections import namedtuple  # noqa: E402

#: the control steps k0 .. k1 - 1 to run, the rows kept, the clock: ``steps`` (1,) int64 is
#: the plant's step count (its time is steps * dt), advanced by the loop
Span = namedtuple("Span", "k0 k1 n_rows decimation t0 control_dt substeps dt steps")
#: the 4-DOF model's arrays: state [eta, q] (8,), model parameters, RK4 workspace
Simplified = namedtuple("Simplified", "state mp ws")
#: a MuJoCo plant: model and data by address, the body, nv, live views of MjData, the
#: hydrodynamic parameters, the workspace and the environment arrays (armftc.engine.effects)
Mujoco = namedtuple("Mujoco", "model data body nv qvel qfrc_applied qfrc_passive qfrc_bias "
                              "xpos xmat xquat warning hp ws mjx")
#: one plant: its kind (PLANT_*), both kinds' arrays (placeholders for the other), its
#: actuator and current arrays ``fx`` (armftc.engine.effects) and its per-axis limits
PlantArgs = namedtuple("PlantArgs", "kind simplified mujoco fx tau_max")
#: a compiled law's constants and state, the state indices kept in each row (telemetry),
#: where the sliding variable s (4,) starts in the state (-1: none)
LawArgs = namedtuple("LawArgs", "params state tel_idx s_lo")
#: the reference and the disturbance (kind, parameters), sensor noise on what the law
#: sees (on, sigma and bias, generator state), the navigation's rates and latencies and the
#: command latency ``nav`` (NAV_SIZE,), the measurements' history ``hist`` (H, 12) and the
#: commands' ``cmdq`` (K + 1, 4) (armftc.engine.effects.navigate, delay_command)
Signals = namedtuple("Signals", "ref_kind ref_p dist_kind dist_p noise_on sn sn_rng nav hist "
                                "cmdq")
#: where results go: the extra columns' offsets, the reaching threshold, the capsize angle,
#: the rows (row j = k // decimation at rows[j - row0]), the online statistics, scratch (BUF_SIZE,)
Outputs = namedtuple("Outputs", "c_ext reach_threshold capsize_rad rows row0 acc buf")
#: one vehicle of the lockstep engine (armftc.engine.lockstep): the closed loop's bundles
#: (its Span's k0 and k1 unused: the engine names the control step)
Vehicle = namedtuple("Vehicle", "span plant la sig out")
#: a plant's thrusters for the kernels: packed parameters (armftc.engine.effects TP_*), the
#: 6 x n wrench matrix, the allocation's matrix, limits, facet normals and offsets, scratch;
#: then the faults (armftc.vehicles.faults): the table ``ft`` (FT_SIZE, n) (rows FT_*), the
#: fault-aware allocation's matrix ``Bw`` and offsets ``hw`` (the healthy ones' shapes), and
#: the MuJoCo model's actuator_gainprm and actuator_biasprm ``gp``, ``bp`` (n, 10) (of no
#: model: scratch arrays of that shape)
ThrusterArrays = namedtuple("ThrusterArrays", "tp B6 Ba lo hi normals offsets work ft Bw hw "
                                              "gp bp")
#: a plant's effects: the current and its generator, whether thrusters act, their arrays,
#: the set-points (data.ctrl on the MuJoCo plants), the thrusts (data.act there), the
#: achieved wrench (6,), the applied [X, Y, Z, N] (4,) and scratch ``aux``
#: (armftc.engine.effects AUX_*)
Effects = namedtuple("Effects", "cur rng th_on th ctrl act ach tau_a aux")
#: the MuJoCo plant's workspace (armftc.engine.mujoco_step.mj_workspace), views of one
#: buffer: jacp, jacr, jacp_dot, jacr_dot (3, nv); T (6, nv): nu = T qvel; mass, matrix
#: (nv, nv) (M_q and the coupled matrix; on a free body stepped in closed form the Cholesky
#: factor of M_RB + M_A and its inverse, written by the plant's prepare()); vecs (5, nv):
#: rows VEC_*; six (6, 6): rows SIX_*; small (8,): the world
#: velocity (3), the continuous yaw (SMALL_YAW), scratch; extra (4, 6): the velocity relative
#: to the water, the current's body-frame rate, the world force and torque at the centre of
#: mass handed to xfrc_applied
MjWorkspace = namedtuple("MjWorkspace", "jacp jacr jacp_dot jacr_dot T mass matrix vecs six "
                                        "small extra")
VEC_QFRC_OTHER, VEC_RHS, VEC_QACC, VEC_QFRC, VEC_TMP = 0, 1, 2, 3, 4
SIX_B, SIX_FORCE, SIX_WRENCH, SIX_TMP, SIX_NU_DOT, SIX_NU6 = 0, 1, 2, 3, 4, 5
SMALL_YAW = 3

# ----------------------------------------------------------------------------- vehicle
#: the hydrodynamic parameters ``hp`` (HP_SIZE,) (armftc.model.hydrodynamics.hydro_params):
#: added mass (6), linear drag (6), quadratic drag (6), buoyancy B (N), displaced mass B / g
HP_ADDED_MASS, HP_LINEAR, HP_QUADRATIC, HP_B, HP_B_OVER_G, HP_SIZE = 0, 6, 12, 18, 19, 20

# ----------------------------------------------------------------------------- effects
#: the current ``cur`` (CUR_SIZE,): world velocity (3) and rate (3) now, the Gauss-Markov
#: mean (3), time constant (s; 0: constant), standard deviation (m/s), the next sample (3)
CUR_SIZE = 16
CUR_V, CUR_VDOT, CUR_MEAN, CUR_TAU, CUR_SIGMA, CUR_NEXT = 0, 3, 6, 9, 10, 11
#: sensor noise ``sn`` (SN_SIZE,) (armftc.model.environment.SensorNoise.packed)
SN_SIZE = 16
#: navigation ``nav`` (NAV_SIZE,): per channel (position x, y; depth z; heading psi; body
#: velocity u, v, w; yaw rate r) its update period and its latency in control steps, the
#: history's length H, whether any channel is held or late, the command latency K (control
#: steps); whether the position and depth between fixes are dead-reckoned, the control
#: period (s) and the dead reckoning's running displacement (3) (effects.navigate)
NAV_CHANNELS = ("position", "depth", "heading", "velocity", "yaw_rate")
NAV_PERIOD, NAV_LATENCY, NAV_H, NAV_ON, NAV_CMD = 0, 5, 10, 11, 12
NAV_DR, NAV_DT, NAV_ACC, NAV_SIZE = 13, 14, 15, 20
#: a history row: [eta (4), eta_dot (4), nu4 (4)] measured at its step, then the dead
#: reckoning's displacement (x, y, z) accumulated before that step
NAV_ROW, NAV_ROW_ACC = 15, 12
#: a channel's entries in a history row [eta (4), eta_dot (4), nu4 (4)] (-1: none)
NAV_ENTRIES = ((0, 1, -1, -1, -1, -1), (2, -1, -1, -1, -1, -1), (3, -1, -1, -1, -1, -1),
               (4, 5, 6, 8, 9, 10), (7, 11, -1, -1, -1, -1))
#: thruster parameters ``tp`` (TP_SIZE,): count, time constant (s), allocation rows (4 or
#: 6), roll and pitch hold gains kp (N m/rad) and kd (N m s/rad), whether the plant has
#: thruster faults, whether its allocation knows them, and the faults active now (bit i:
#: thruster i; the kernels' cache of the state the table's FT_G, FT_B rows hold)
TP_N, TP_TAU, TP_ROWS, TP_KP, TP_KD, TP_FAULTS, TP_AWARE, TP_MASK = 0, 1, 2, 3, 4, 5, 6, 7
TP_SIZE = 8
#: the fault table ``ft`` (FT_SIZE, n), a column a thruster: while t0 <= t < t1 the thruster
#: delivers gain * thrust + offset (N), else its thrust (t0 = inf: never); the MuJoCo
#: model's healthy actuator gain; the gain and offset in force now (1, 0 when healthy); the
#: thrust delivered at the last read-out (N)
FT_GAIN, FT_OFFSET, FT_T0, FT_T1, FT_GAIN0, FT_G, FT_B, FT_THRUST = 0, 1, 2, 3, 4, 5, 6, 7
FT_SIZE = 8
#: ``aux`` (AUX_SIZE,) of the full plant steps: the last saturation scale, scratch
AUX_SIZE = 16
AUX_SCALE = 0
#: ``env`` (ENV_SIZE,) of mj_plant_step: the current's world velocity (3) and rate (3) over
#: the step, where the wrench goes (0: qfrc_applied, 1: xfrc_applied), whether the model has
#: actuators, whether the body is one free body stepped in closed form (ENV_FREE: the plant's
#: prepare() sets it, with the constant body-frame mass matrix's factor in ``mass``, its
#: inverse in ``matrix``)
ENV_SIZE = 9
ENV_XFRC, ENV_ACTUATED, ENV_FREE = 6, 7, 8

# ----------------------------------------------------------------------------- laws
# ARM-FTC gains g: alpha beta K1(4) K2(4) Fn(4) g1(2) g1_exp g2(2) g2_exp mu psi_gain
#          sigma(4) phi_max phi_min eps delta e_min s_min freeze adaptive   -> 36 values
# state cs: integral(4) phi_hat(32) phi_hat_dot(32) e_prev(4) s(4) tau_world(4) has_prev
#           t_prev has_t (83), then scratch: Z (4 x 32 = 128), work (16)  -> 227 values
ARMFTC_GAINS = 36
ARMFTC_STATE = 227
ARMFTC_Z = 83
# RISE gains: a1 a2 ks b feedforward m4(4)                          -> 9 values
# state: integral(4) e2_0(4) integrand_prev(4) s(4) tau_world(4) has_e2_0 has_prev t_prev
#        has_t (24), then scratch: work (12)                         -> 36 values
RISE_GAINS = 9
RISE_STATE = 36
