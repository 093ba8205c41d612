"""MuJoCo's C API reached from numba-compiled code: the addresses of ``mj_step1``, ``mj_step2``, ``mj_applyFT`` and
``mj_objectVelocity`` (the substep loop's ``FUNCTIONS``) and of ``mj_kinematics``, ``mj_comPos``, ``mj_jacSite`` and
``mju_mat2Quat`` (the CLIK table's ``KINEMATICS_FUNCTIONS``) in the ``libmujoco`` shared library that the ``mujoco``
Python package itself links (so the same library instance and global state), and numba intrinsics that call a C
function through such an address.

The raw ``mjModel*``/``mjData*`` pointers come from the bindings' ``_address`` attribute, which is not a public
API of the ``mujoco`` package; ``capi_problem()`` checks everything this module relies on (the pinned version, the
library file, the symbols, ``_address``) and says what is missing, so the envs fall back to the Python path with a
notice instead of crashing. Addresses are passed as integer arguments (never baked into the compiled code), so
the kernels can be cached on disk by numba.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import mujoco
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

TESTED_MUJOCO_VERSIONS = ("4.0.1",)
"""The ``mujoco`` versions whose mjModel/mjData layout and C signatures this module was checked against."""

FUNCTIONS = ("mj_step1", "mj_step2", "mj_applyFT", "mj_objectVelocity")
"""The C functions the compiled substep loop calls, in the order of ``function_addresses()``."""

KINEMATICS_FUNCTIONS = ("mj_kinematics", "mj_comPos", "mj_jacSite", "mju_mat2Quat")
"""The C functions the compiled CLIK table calls (``exo_gym.compiled.clik_kernel``), in the order of
``addresses_of(KINEMATICS_FUNCTIONS)``: ``call_step`` calls the first two (the same ``void fn(const mjModel*,
mjData*)`` signature as mj_step1), ``call_jac_site`` the third, ``call_mat2quat`` the fourth."""


def _library_path() -> Path | None:
    here = Path(mujoco.__file__).parent
    found = sorted(here.glob("libmujoco.so*")) + sorted(here.glob("libmujoco*.dylib")) + sorted(here.glob("mujoco.dll"))
    return found[0] if found else None


@functools.cache
def _library() -> ctypes.CDLL:
    path = _library_path()
    if path is None:
        raise OSError("no libmujoco shared library in the mujoco package directory")
    return ctypes.CDLL(str(path))


@functools.cache
def capi_problem() -> str | None:
    """None if the compiled path can use MuJoCo's C API here, else why not (one line)."""
    if mujoco.__version__ not in TESTED_MUJOCO_VERSIONS:
        return f"mujoco {mujoco.__version__} is not one of the tested versions {TESTED_MUJOCO_VERSIONS}"
    try:
        lib = _library()
        for name in FUNCTIONS:
            getattr(lib, name)
    except (OSError, AttributeError) as exc:
        return f"MuJoCo's C library is not usable from compiled code ({exc})"
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint/><geom size='0.1'/></body></worldbody></mujoco>"
    )
    d = mujoco.MjData(m)
    if not (isinstance(getattr(m, "_address", None), int) and isinstance(getattr(d, "_address", None), int)):
        return "the mujoco bindings do not expose the raw mjModel/mjData pointers (_address)"
    return None


def function_addresses() -> tuple[int, ...]:
    """Addresses of ``FUNCTIONS`` (call ``capi_problem()`` first)."""
    return addresses_of(FUNCTIONS)


def symbols_problem(names: tuple[str, ...]) -> str | None:
    """None if the C library has every function of ``names`` (after ``capi_problem()`` is None), else why not."""
    try:
        lib = _library()
        for name in names:
            getattr(lib, name)
    except (OSError, AttributeError) as exc:
        return f"MuJoCo's C library is not usable from compiled code ({exc})"
    return None


def addresses_of(names: tuple[str, ...]) -> tuple[int, ...]:
    """Addresses of the C functions ``names`` in the library the bindings link (check ``symbols_problem`` first)."""
    lib = _library()
    addresses = []
    for name in names:
        address = ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
        if address is None:  # a symbol ctypes found is never at NULL; the check narrows the Optional
            raise RuntimeError(f"{name} resolved to a NULL address")
        addresses.append(address)
    return tuple(addresses)


def model_address(model: mujoco.MjModel) -> int:
    """The raw ``mjModel*`` of a bindings' model (private attribute ``_address``; see ``capi_problem``)."""
    return int(model._address)


def data_address(data: mujoco.MjData) -> int:
    """The raw ``mjData*`` of a bindings' data (private attribute ``_address``; see ``capi_problem``)."""
    return int(data._address)


_I8P = ir.IntType(8).as_pointer()
_I32 = ir.IntType(32)


def _ptr(builder: ir.IRBuilder, value: ir.Value) -> ir.Value:
    return builder.inttoptr(value, _I8P)


def _int32(builder: ir.IRBuilder, value: ir.Value) -> ir.Value:
    return builder.trunc(value, _I32) if value.type.width > 32 else builder.sext(value, _I32)


@intrinsic
def call_step(typingctx, fn, m, d):
    """``void fn(const mjModel* m, mjData* d)`` at address ``fn`` (mj_step1, mj_step2)."""
    if not all(isinstance(t, types.Integer) for t in (fn, m, d)):
        return None

    def codegen(context, builder, signature, args):
        f, pm, pd = args
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [_ptr(builder, pm), _ptr(builder, pd)])
        return context.get_dummy_value()

    return types.void(fn, m, d), codegen


@intrinsic
def call_apply_ft(typingctx, fn, m, d, force, torque, point, body, qfrc):
    """``mj_applyFT(m, d, force[3], torque[3], point[3], body, qfrc_target)``; the arrays as data addresses."""
    if not all(isinstance(t, types.Integer) for t in (fn, m, d, force, torque, point, body, qfrc)):
        return None

    def codegen(context, builder, signature, args):
        f, pm, pd, pf, pt, pp, b, pq = args
        fnty = ir.FunctionType(ir.VoidType(), [_I8P] * 5 + [_I32, _I8P])
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [_ptr(builder, x) for x in (pm, pd, pf, pt, pp)] + [_int32(builder, b), _ptr(builder, pq)],
        )
        return context.get_dummy_value()

    return types.void(fn, m, d, force, torque, point, body, qfrc), codegen


@intrinsic
def call_object_velocity(typingctx, fn, m, d, objtype, objid, res, flg_local):
    """``mj_objectVelocity(m, d, objtype, objid, res[6], flg_local)``; ``res`` as a data address."""
    if not all(isinstance(t, types.Integer) for t in (fn, m, d, objtype, objid, res, flg_local)):
        return None

    def codegen(context, builder, signature, args):
        f, pm, pd, ot, oi, pr, fl = args
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P, _I32, _I32, _I8P, _I32])
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [
                _ptr(builder, pm),
                _ptr(builder, pd),
                _int32(builder, ot),
                _int32(builder, oi),
                _ptr(builder, pr),
                _int32(builder, fl),
            ],
        )
        return context.get_dummy_value()

    return types.void(fn, m, d, objtype, objid, res, flg_local), codegen


@intrinsic
def call_jac_site(typingctx, fn, m, d, jacp, jacr, site):
    """``mj_jacSite(m, d, jacp[3·nv], jacr[3·nv], site)``; the Jacobians as data addresses (0: not computed)."""
    if not all(isinstance(t, types.Integer) for t in (fn, m, d, jacp, jacr, site)):
        return None

    def codegen(context, builder, signature, args):
        f, pm, pd, pp, pr, s = args
        fnty = ir.FunctionType(ir.VoidType(), [_I8P] * 4 + [_I32])
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [_ptr(builder, x) for x in (pm, pd, pp, pr)] + [_int32(builder, s)],
        )
        return context.get_dummy_value()

    return types.void(fn, m, d, jacp, jacr, site), codegen


@intrinsic
def call_mat2quat(typingctx, fn, quat, mat):
    """``mju_mat2Quat(quat[4], mat[9])``; both as data addresses."""
    if not all(isinstance(t, types.Integer) for t in (fn, quat, mat)):
        return None

    def codegen(context, builder, signature, args):
        f, pq, pm = args
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [_ptr(builder, pq), _ptr(builder, pm)])
        return context.get_dummy_value()

    return types.void(fn, quat, mat), codegen


@intrinsic
def f64_ptr(typingctx, addr):
    """The address ``addr`` as a ``double*`` (for ``numba.carray``)."""
    if not isinstance(addr, types.Integer):
        return None
    ptr = types.CPointer(types.float64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr))

    return ptr(addr), codegen


@intrinsic
def i32_ptr(typingctx, addr):
    """The address ``addr`` as an ``int*`` (for ``numba.carray``)."""
    if not isinstance(addr, types.Integer):
        return None
    ptr = types.CPointer(types.int32)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr))

    return ptr(addr), codegen


@intrinsic
def i64_ptr(typingctx, addr):
    """The address ``addr`` as an ``int64_t*`` (for ``numba.carray``)."""
    if not isinstance(addr, types.Integer):
        return None
    ptr = types.CPointer(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr))

    return ptr(addr), codegen
