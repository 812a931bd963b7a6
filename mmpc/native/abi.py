"""The kernel's C ABI as ctypes sees it: its version, the argument structs (mirrored from kernel.cpp, their sizes
checked against the library's ``mmpc_layout`` by :func:`mmpc.native.loader.layout_mismatch`) and array addresses."""

from __future__ import annotations

import ctypes

import numpy as np

__all__ = [
    "ABI_VERSION",
    "ADDR",
    "BaseBatchArgs",
    "BaseStepArgs",
    "BaseTrackArgs",
    "BatchArgs",
    "CmpcStepArgs",
    "DaqpApi",
    "FusedArgs",
    "PlantStepArgs",
    "ptr",
]

ABI_VERSION = 16

ADDR = ctypes.c_void_p  # float64 arrays pass as addresses (ndarray.ctypes.data: ~20x cheaper than data_as)


class FusedArgs(ctypes.Structure):
    """The arguments of ``mmpc_fused_run`` (kernel.cpp); arrays are float64, nv long (rec_*: rows of nv)."""

    _fields_ = [
        ("ctrl", ctypes.c_void_p),
        ("plant", ctypes.c_void_p),
        ("i0", ctypes.c_int64),
        ("n_steps", ctypes.c_int64),
        ("k", ctypes.c_int64),
        ("bad", ctypes.c_int64),
        ("stages", ctypes.c_int32),
        ("every", ctypes.c_int32),
        ("rec_every", ctypes.c_int32),
        ("pad", ctypes.c_int32),
        ("dt", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        *((name, ADDR) for name in ("kp", "kd", "q_goal", "lim", "q", "v", "tau", "a_cmd", "y")),
        *((f"rec_{name}", ADDR) for name in ("t", "q", "w", "a", "tau", "y", "a_cmd")),
        ("noise", ADDR),
        ("cmds", ADDR),
        ("delay", ctypes.c_int32),
        ("pad2", ctypes.c_int32),
    ]


def ptr(x: np.ndarray | None) -> int | None:
    """The address of the data of a C-contiguous float64 array (``None``: NULL)."""
    if x is None:
        return None
    if x.dtype != np.float64 or not x.flags.c_contiguous:
        raise ValueError("the native kernel needs C-contiguous float64 arrays")
    return x.ctypes.data


class BatchArgs(ctypes.Structure):
    """The arguments of ``mmpc_batch_setpoint`` (batch.hpp): (B, n) float64 arrays, C-ordered."""

    _fields_ = [
        ("robot", ctypes.c_void_p),
        ("batch", ctypes.c_int64),
        ("n_steps", ctypes.c_int64),
        ("stages", ctypes.c_int32),
        ("block", ctypes.c_int32),
        ("dt", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        *(
            (name, ADDR)
            for name in (
                "q",
                "v",
                "kp",
                "kd",
                "goal",
                "tol",
                "ndir",
                "sum_e2",
                "sum_ed2",
                "last_out",
                "beyond",
                "tau_min",
                "tau_max",
                "power_sum",
                "p_first",
                "p_last",
                "diverged",
                "t_div",
            )
        ),
    ]


def _of(kind: type, *names: str) -> list[tuple[str, type]]:
    """ctypes fields of one type, in order."""
    return [(name, kind) for name in names]


def _base_head(robot: str) -> list[tuple[str, type]]:
    """The prefix the base structs share (base_step.hpp, plant_step.hpp, base_track.hpp): the plant's copy, its S
    buffer and u, n_eta, the yaw's index in q and the integrator's stages."""
    return [(robot, ctypes.c_void_p), *_of(ADDR, "S", "u"), *_of(ctypes.c_int32, "m", "yaw_q", "stages")]


class BaseStepArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_step`` (kernel.cpp)."""

    _fields_ = [
        *_base_head("robot"),
        ("pad", ctypes.c_int32),
        ("dt", ctypes.c_double),
        *_of(ADDR, "q", "eta", "tau", "q_next", "eta_next", "deta"),
    ]


class PlantStepArgs(ctypes.Structure):
    """The arguments of ``mmpc_plant_step`` (plant_step.hpp): the general loop's step after the controller's call."""

    _fields_ = [
        *_base_head("robot"),
        ("rec_every", ctypes.c_int32),
        *_of(ctypes.c_double, "dt", "max_speed"),
        *_of(ADDR, "Q", "W"),
        *_of(ctypes.c_int64, "r", "i", "k"),
        *_of(ADDR, "tau", "rec_q", "rec_w", "rec_a", "rec_tau"),
    ]


class RobustArgs(ctypes.Structure):
    """The robust laws' terms and state in ``BaseTrackArgs`` (mm_robust.hpp)."""

    _fields_ = [
        *_of(ctypes.c_int32, "integral", "banded"),
        *_of(ADDR, "ki", "band", "z"),
        ("z_t_prev", ctypes.c_double),
        *_of(ctypes.c_int32, "n_obs", "pad"),
        ("obs", ctypes.c_void_p),
        *_of(ADDR, "gain", "r", "integ", "beta", "tau_prev"),
        ("t_prev", ctypes.c_double),
        *_of(ADDR, "tau_limit", "sim_limit"),
    ]


class BaseTrackArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_track_run`` (base_track.hpp): a base's I/O-linearizing tracking loop."""

    _fields_ = [
        *_base_head("plant"),
        *_of(ctypes.c_int32, "rec_every", "every", "feedforward", "quintic", "c_yaw_q"),
        ("ctrl", ctypes.c_void_p),
        *_of(ADDR, "cS", "cu", "geo", "kp", "kd", "ff", "ref"),
        ("gemv", ctypes.c_void_p),
        *_of(ctypes.c_double, "dt", "max_speed"),
        *_of(ctypes.c_int64, "i0", "n_steps", "k", "bad"),
        *_of(ctypes.c_int32, "status", "pad"),
        *_of(ADDR, "q", "eta", "tau", "y", "y_ref", "v_ref", "a_cmd"),
        *_of(ADDR, *(f"rec_{name}" for name in ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd"))),
        *_of(ctypes.c_int32, "n_out", "mc"),
        *_of(ADDR, "o_y", "o_y_ref", "o_v_ref", "o_a_cmd", "rec_phase"),
        *_of(ctypes.c_int32, "n_arm", "phase", "n_map", "coupled"),
        ("t_stop", ctypes.c_double),
        ("arm", ctypes.c_void_p),
        *_of(ADDR, "arm_q", "map_src", "map_dst", "q_base", "arm_kp", "arm_kd", "arm_ff", "arm_goal", "sw"),
        ("ddot", ctypes.c_void_p),
        ("within_since", ctypes.c_double),
        ("rb", RobustArgs),
    ]


class BaseBatchArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_batch_run`` (base_batch.hpp): a batch of closed-form base tracking runs."""

    _fields_ = [
        *_of(ctypes.c_int64, "batch", "n_steps"),
        *_of(ctypes.c_int32, "stages", "every", "rec_every", "feedforward", "quintic", "relative"),
        *_of(ctypes.c_double, "dt", "max_speed", "t_move", "band"),
        *_of(ADDR, "geo", "ff", "ref", "plant", "ctrl", "x0", "kp", "kd"),
        *_of(ADDR, "sum_e2", "sum_ed2", "tau_max", "tau_min", "settling", "final_error", "window_end", "diverged"),
    ]


class CmpcStepArgs(ctypes.Structure):
    """The arguments of ``mmpc_cmpc_step`` and ``mmpc_cmpc_torque`` (cmpc_step.hpp): fl-cmpc's step around its QP
    on buffers :class:`mmpc.control.constrained.ConstrainedMPC` owns (its size is checked against
    ``mmpc_cmpc_args_size``)."""

    _fields_ = [
        ("robot", ctypes.c_void_p),
        *_of(ctypes.c_int32, "n", "N", "nb", "m", "n_kinds", "n_viable", "feedforward", "has_prev", "status", "pad"),
        *_of(ctypes.c_double, "dt", "delay", "backoff", "eps", "excess"),
        *_of(ADDR, "G", "T", "kdt", "H_inv", "S_scale", "t_end", "tau_min", "tau_max", "v_max", "q_min", "q_max"),
        *_of(ADDR, "kinds", "viable", "brake", "pq_end", "pv_end"),
        *_of(ADDR, "q_in", "v_in", "sent", "ref_pos", "ref_vel", "ref_acc", "x_prev"),
        *_of(ADDR, "q", "v", "nle", "g", "C", "lo", "hi", "x", "tau", "out"),
        *_of(ctypes.c_int32, "ref_k", "pad2"),
        *_of(ctypes.c_double, "t", "ref_h", "ref_duration"),
        *_of(ADDR, "times", "knot_q", "knot_v", "knot_a", "ref_start", "ref_goal"),
        *_of(ctypes.c_void_p, "qp_tau", "qp_full"),
        *_of(ADDR, "warm_idx", "z_tau", "z_full", "z0"),
        *_of(ctypes.c_int32, "warm_start", "has_z_tau", "has_z_full", "stage", "applied", "qp_flag", "qp_iter"),
        *_of(ctypes.c_int32, "iterations", "fallbacks", "cold_retries"),
        *_of(ADDR, "a_cmd", "y", "y_ref", "v_ref"),
    ]


class DaqpApi(ctypes.Structure):
    """The functions of DAQP's C API the kernel calls (daqp_route.hpp): their addresses in the ``daqp`` extension
    (:mod:`mmpc.native.daqp`)."""

    _fields_ = _of(
        ctypes.c_void_p, "allocate_settings", "setup_main", "update_ldp", "solve", "free_workspace", "free_ldp"
    )
