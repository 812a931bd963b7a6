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
    "FusedArgs",
    "PlantStepArgs",
    "ptr",
]

ABI_VERSION = 9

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


class BaseStepArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_step`` (kernel.cpp)."""

    _fields_ = [
        ("robot", ctypes.c_void_p),
        ("S", ADDR),
        ("u", ADDR),
        ("m", ctypes.c_int32),
        ("yaw_q", ctypes.c_int32),
        ("stages", ctypes.c_int32),
        ("pad", ctypes.c_int32),
        ("dt", ctypes.c_double),
        *((name, ADDR) for name in ("q", "eta", "tau", "q_next", "eta_next", "deta")),
    ]


class PlantStepArgs(ctypes.Structure):
    """The arguments of ``mmpc_plant_step`` (plant_step.hpp): the general loop's step after the controller's call."""

    _fields_ = [
        ("robot", ctypes.c_void_p),
        ("S", ADDR),
        ("u", ADDR),
        ("m", ctypes.c_int32),
        ("yaw_q", ctypes.c_int32),
        ("stages", ctypes.c_int32),
        ("rec_every", ctypes.c_int32),
        ("dt", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        ("Q", ADDR),
        ("W", ADDR),
        ("r", ctypes.c_int64),
        ("i", ctypes.c_int64),
        ("k", ctypes.c_int64),
        *((name, ADDR) for name in ("tau", "rec_q", "rec_w", "rec_a", "rec_tau")),
    ]


class BaseTrackArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_track_run`` (base_track.hpp): a base's I/O-linearizing tracking loop."""

    _fields_ = [
        ("plant", ctypes.c_void_p),
        ("S", ADDR),
        ("u", ADDR),
        *((name, ctypes.c_int32) for name in ("m", "yaw_q", "stages", "rec_every", "every", "feedforward")),
        *((name, ctypes.c_int32) for name in ("quintic", "c_yaw_q")),
        ("ctrl", ctypes.c_void_p),
        ("cS", ADDR),
        ("cu", ADDR),
        *((name, ADDR) for name in ("geo", "kp", "kd", "ff", "ref")),
        ("gemv", ctypes.c_void_p),
        ("dt", ctypes.c_double),
        ("max_speed", ctypes.c_double),
        *((name, ctypes.c_int64) for name in ("i0", "n_steps", "k", "bad")),
        ("status", ctypes.c_int32),
        ("pad", ctypes.c_int32),
        *((name, ADDR) for name in ("q", "eta", "tau", "y", "y_ref", "v_ref", "a_cmd")),
        *((f"rec_{name}", ADDR) for name in ("t", "q", "w", "a", "tau", "y", "y_ref", "v_ref", "a_cmd")),
        ("n_out", ctypes.c_int32),
        ("mc", ctypes.c_int32),
        *((f"o_{name}", ADDR) for name in ("y", "y_ref", "v_ref", "a_cmd")),
        ("rec_phase", ADDR),
        *((name, ctypes.c_int32) for name in ("n_arm", "phase", "n_map", "pad3")),
        ("t_stop", ctypes.c_double),
        ("arm", ctypes.c_void_p),
        *((name, ADDR) for name in ("arm_q", "map_src", "map_dst", "q_base", "arm_kp", "arm_kd", "arm_ff", "arm_goal")),
    ]


class BaseBatchArgs(ctypes.Structure):
    """The arguments of ``mmpc_base_batch_run`` (base_batch.hpp): a batch of closed-form base tracking runs."""

    _fields_ = [
        ("batch", ctypes.c_int64),
        ("n_steps", ctypes.c_int64),
        *((name, ctypes.c_int32) for name in ("stages", "every", "rec_every", "feedforward", "quintic", "relative")),
        *((name, ctypes.c_double) for name in ("dt", "max_speed", "t_move", "band")),
        *((name, ADDR) for name in ("geo", "ff", "ref", "plant", "ctrl", "x0", "kp", "kd")),
        *((name, ADDR) for name in ("sum_e2", "sum_ed2", "tau_max", "tau_min", "settling", "final_error")),
        ("window_end", ADDR),
        ("diverged", ADDR),
    ]
