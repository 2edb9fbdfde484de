"""The compiled time loop of the transient analysis (numba, cached on disk).

Per step the linear part is one solve with a cached factorization of ``A = G + a0 C`` and the
devices a Newton iteration on their controlling voltages only; integration is trapezoidal or
BDF2 with an LTE-controlled step.  Derivation and design: docs/analysis.md, "The transient
kernel", and docs/architecture.md, "The kernel's port reduction".

All state lives in arrays owned by :mod:`circuitlab.analysis.tran`, so the
loop can return every so often (progress bar, growing output buffers) and
resume where it stopped.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import sys
import types

import circuitlab.analysis.jit_cache  # noqa: F401  (first: numba's cache goes to the user cache folder)
import numba
import numpy as np

from circuitlab import devices as _devices
from circuitlab.analysis import waveforms as _waveforms
from circuitlab.analysis.tran_state import F, I, STATUS

__all__ = ["run", "run_sparse", "run_for", "STATUS", "F", "I", "MAX_KINDS"]

_jit = numba.njit(cache=True, nogil=True)


def _rebind(function, namespace, *, cache: bool = True, inline: str = "never"):
    """A copy of ``function`` whose globals are ``namespace`` (compiled callees)."""
    copy = types.FunctionType(function.__code__, namespace, function.__name__,
                              function.__defaults__, function.__closure__)
    copy.__qualname__ = function.__qualname__
    copy.__module__ = function.__module__
    return (_jit if cache else numba.njit(nogil=True, inline=inline))(copy)


# The device and waveform equations are written once, as plain Python in
# circuitlab.devices / circuitlab.analysis.waveforms; here they are compiled with
# their callees resolved to the compiled versions.
_compiled_modules: dict[str, dict] = {}


def _compiled_namespace(module: types.ModuleType) -> dict:
    """The functions of a device module rebound to compiled callees (memoized by module).

    Module-level numbers become literals; functions imported from another
    ``circuitlab.devices`` module resolve to that module's compiled versions; every
    other function in the module's namespace is compiled with this namespace.
    Nothing is compiled until the kernel calls it.
    """
    name = module.__name__
    if name in _compiled_modules:
        return _compiled_modules[name]
    namespace: dict = {}
    own = []
    for key, value in vars(module).items():
        if isinstance(value, types.ModuleType):
            namespace[key] = value
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            namespace[key] = value
        elif isinstance(value, types.FunctionType):
            origin = value.__module__ or ""
            if origin != name and origin.startswith("circuitlab.devices") and origin in sys.modules:
                namespace[key] = _compiled_namespace(sys.modules[origin])[value.__name__]
            else:  # the module's own (or a plug-in's) functions
                own.append(key)
    _compiled_modules[name] = namespace
    # inlined into the dispatch (a call per Newton iteration cost ~1.5x in the loop), and
    # not cached on their own: numba would key a device function's cache by its own file
    # only, and keep a stale callee from another file (junction.py) linked in; the time
    # loop that calls them is cached with them inside, under the devices' fingerprint
    for key in own:
        namespace[key] = _rebind(getattr(module, key), namespace, cache=False, inline="always")
    return namespace


#: device kinds the dispatch can reach (slots beyond the registry do nothing)
MAX_KINDS = 12


def _no_evaluate(u, p, c, g, q, cq):
    return None


def _no_accept(u, p):
    return None


def _no_limit(u_new, u_old, p, out):
    for j in range(u_new.shape[0]):
        out[j] = u_new[j]
    return False


def _make_dispatch(fingerprint: int):
    """The kind dispatch of ``evaluate``, ``limit`` and ``accept``, tied to the registry's fingerprint.

    Plain Python: :func:`_build` compiles it with ``evaluate_<k>`` / ``limit_<k>``
    bound to the registry's devices.  numba caches a function's compiled code with its
    callees linked in, keyed by its own bytecode and closure: the fingerprint in the
    closure keeps the cached dispatch of one registry from serving another.
    """

    def evaluate_device(kind, u, p, c, g, q, cq):
        """The device equations of kind ``kind``."""
        if fingerprint < 0:  # never (see _make_source_functions)
            return
        if kind == 0:
            evaluate_0(u, p, c, g, q, cq)
        elif kind == 1:
            evaluate_1(u, p, c, g, q, cq)
        elif kind == 2:
            evaluate_2(u, p, c, g, q, cq)
        elif kind == 3:
            evaluate_3(u, p, c, g, q, cq)
        elif kind == 4:
            evaluate_4(u, p, c, g, q, cq)
        elif kind == 5:
            evaluate_5(u, p, c, g, q, cq)
        elif kind == 6:
            evaluate_6(u, p, c, g, q, cq)
        elif kind == 7:
            evaluate_7(u, p, c, g, q, cq)
        elif kind == 8:
            evaluate_8(u, p, c, g, q, cq)
        elif kind == 9:
            evaluate_9(u, p, c, g, q, cq)
        elif kind == 10:
            evaluate_10(u, p, c, g, q, cq)
        else:
            evaluate_11(u, p, c, g, q, cq)

    def limit_device(kind, u_new, u_old, p, out):
        """The Newton-step limiting of kind ``kind``."""
        if fingerprint < 0:  # never
            return False
        if kind == 0:
            return limit_0(u_new, u_old, p, out)
        if kind == 1:
            return limit_1(u_new, u_old, p, out)
        if kind == 2:
            return limit_2(u_new, u_old, p, out)
        if kind == 3:
            return limit_3(u_new, u_old, p, out)
        if kind == 4:
            return limit_4(u_new, u_old, p, out)
        if kind == 5:
            return limit_5(u_new, u_old, p, out)
        if kind == 6:
            return limit_6(u_new, u_old, p, out)
        if kind == 7:
            return limit_7(u_new, u_old, p, out)
        if kind == 8:
            return limit_8(u_new, u_old, p, out)
        if kind == 9:
            return limit_9(u_new, u_old, p, out)
        if kind == 10:
            return limit_10(u_new, u_old, p, out)
        return limit_11(u_new, u_old, p, out)

    def accept_device(kind, u, p):
        """The accepted-step hook of kind ``kind`` (a switch records its state in ``p``)."""
        if fingerprint < 0:  # never
            return
        if kind == 0:
            accept_0(u, p)
        elif kind == 1:
            accept_1(u, p)
        elif kind == 2:
            accept_2(u, p)
        elif kind == 3:
            accept_3(u, p)
        elif kind == 4:
            accept_4(u, p)
        elif kind == 5:
            accept_5(u, p)
        elif kind == 6:
            accept_6(u, p)
        elif kind == 7:
            accept_7(u, p)
        elif kind == 8:
            accept_8(u, p)
        elif kind == 9:
            accept_9(u, p)
        elif kind == 10:
            accept_10(u, p)
        else:
            accept_11(u, p)

    return evaluate_device, limit_device, accept_device


def _dispatch_namespace(modules) -> dict:
    """``evaluate_<k>`` / ``limit_<k>`` for the device modules in kind order."""
    if len(modules) > MAX_KINDS:
        raise ValueError(f"the transient kernel dispatches at most {MAX_KINDS} device kinds")
    namespace: dict = {}
    for k in range(MAX_KINDS):
        if k < len(modules):
            compiled = _compiled_namespace(modules[k])
            namespace[f"evaluate_{k}"] = compiled["evaluate"]
            namespace[f"limit_{k}"] = compiled["limit"]
            # the optional accepted-step hook (state memory: a switch's on/off state)
            namespace[f"accept_{k}"] = compiled["accept"] if "accept" in compiled else _jit(_no_accept)
        else:
            namespace[f"evaluate_{k}"] = _jit(_no_evaluate)
            namespace[f"limit_{k}"] = _jit(_no_limit)
            namespace[f"accept_{k}"] = _jit(_no_accept)
    return namespace


_wave_namespace: dict = {"math": math}
for _name in ("sin_value", "pulse_value", "pwl_local_time", "first_greater", "pulse_next_corner"):
    _wave_namespace[_name] = _rebind(getattr(_waveforms, _name), _wave_namespace)
for _name in ("pwl_value", "pwl_next_corner"):
    _wave_namespace[_name] = _rebind(getattr(_waveforms, _name), _wave_namespace)
_sin_value = _wave_namespace["sin_value"]
_pulse_value = _wave_namespace["pulse_value"]
_pwl_value = _wave_namespace["pwl_value"]
_pulse_next_corner = _wave_namespace["pulse_next_corner"]
_pwl_next_corner = _wave_namespace["pwl_next_corner"]


# plain integer constants for the compiled code (numba cannot read class attributes)
ST_DONE, ST_CHUNK, ST_FULL, ST_TOO_SMALL, ST_SINGULAR = (STATUS.DONE, STATUS.CHUNK, STATUS.FULL,
                                                         STATUS.TOO_SMALL, STATUS.SINGULAR)
F_T, F_H_NEXT, F_H_PREV, F_NEXT_BREAK, F_FAIL_TIME = (F.T, F.H_NEXT, F.H_PREV, F.NEXT_BREAK,
                                                      F.FAIL_TIME)
I_HISTORY, I_RESTART, I_ACCEPTED, I_REJECTED, I_NEWTON, I_OUT_COUNT = (
    I.HISTORY, I.RESTART, I.ACCEPTED, I.REJECTED, I.NEWTON, I.OUT_COUNT)
I_CACHE_NEXT, I_FACTORIZATIONS, I_FAIL_PORT, I_FAIL_UNKNOWN = (
    I.CACHE_NEXT, I.FACTORIZATIONS, I.FAIL_PORT, I.FAIL_UNKNOWN)
I_BREAKPOINT_SOURCE, I_LTE_REJECTED = I.BREAKPOINT_SOURCE, I.LTE_REJECTED
ST_FACTOR, F_FACTOR_A0, I_FACTOR_SLOT = STATUS.FACTOR, F.FACTOR_A0, I.FACTOR_SLOT


def _dependency_fingerprint(modules=None) -> int:
    """A hash of the device and waveform sources the kernel compiles in.

    numba's on-disk cache of a function is invalidated when *its* file changes, not when
    a callee's file does; the kernel is therefore a closure over this fingerprint, which
    numba hashes into the cache key, so editing a device module or waveforms.py (or
    registering another device) recompiles it.

    Parameters
    ----------
    modules
        The device modules in kind order (None: the built-in ones).
    """
    if modules is None:
        modules = tuple(_devices.DEVICES[name] for name in _devices.BUILTIN)
    digest = hashlib.sha256()
    digest.update(inspect.getsource(_waveforms).encode())
    # the device sources: all of circuitlab.devices, and the registry's modules
    for name in sorted(n for n in sys.modules if n.startswith("circuitlab.devices")):
        digest.update(inspect.getsource(sys.modules[name]).encode())
    for module in modules:
        digest.update(module.__name__.encode())
        for function in (module.evaluate, module.limit, getattr(module, "accept", None)):
            if function is None:
                continue
            digest.update(inspect.getsource(function).encode())
    return int.from_bytes(digest.digest()[:7], "little")


def _make_source_functions(fingerprint: int):
    """The compiled source evaluation and breakpoint search, tied to the sources' fingerprint.

    Like :func:`_make_run`: numba caches a function's compiled code with its callees
    linked in, keyed by the function's own bytecode and closure, so without the
    fingerprint a cached ``_source_value`` would keep an old ``pulse_value`` after
    waveforms.py changes (a stale kernel ignored PULSE's NP).
    """

    @_jit
    def source_value(k, t, kind, par, pwl_t, pwl_v, off, length, cursor):
        if fingerprint < 0:  # never: ties the compiled code (and its cache) to the sources
            return 0.0
        kk = kind[k]
        if kk == 0:
            return par[k, 0]
        if kk == 1:
            return _sin_value(t, par[k])
        if kk == 2:
            return _pulse_value(t, par[k])
        value, cur = _pwl_value(t, par[k], pwl_t, pwl_v, off[k], length[k], cursor[k])
        cursor[k] = cur
        return value

    @_jit
    def next_breakpoint(t, kind, par, pwl_t, off, length, reset, which):
        """Earliest source corner after ``t``; ``which[0]`` = 1 if a source restarting
        the integration has a corner there."""
        best = math.inf
        flag = 0
        if fingerprint < 0:  # never (see source_value)
            return best
        for k in range(kind.shape[0]):
            kk = kind[k]
            c = math.inf
            if kk == 1:
                if par[k, 3] > t:
                    c = par[k, 3]
            elif kk == 2:
                c = _pulse_next_corner(t, par[k])
            elif kk == 3:
                c = _pwl_next_corner(t, par[k], pwl_t, off[k], length[k])
            if c == math.inf:
                continue
            if best == math.inf or c < best - 1e-15 * abs(best):
                best = c
                flag = reset[k]
            elif c <= best + 1e-15 * abs(best) and reset[k] == 1:
                flag = 1
        which[0] = flag
        return best

    return source_value, next_breakpoint


_source_value, _next_breakpoint = _make_source_functions(_dependency_fingerprint())


@_jit
def _lu_factor(a, piv):
    """In-place LU with partial pivoting; returns False if singular."""
    return _lu_factor_leading(a, piv, a.shape[0])


@_jit
def _lu_solve(a, piv, b):
    """Solve in place: ``b`` becomes ``A^-1 b``."""
    _lu_solve_leading(a, piv, b, a.shape[0])


@_jit
def _lu_factor_leading(a, piv, n):
    """In-place LU with partial pivoting of the leading ``n x n`` block; False if singular."""
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > big:
                big = v
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
    return True


@_jit
def _lu_solve_leading(a, piv, b, n):
    """Solve in place with the leading ``n x n`` block: ``b[:n]`` becomes ``A^-1 b[:n]``."""
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


@_jit
def _row_pattern(slot, M, ptr, col):
    """Columns of the nonzeros of ``M[slot]`` by row (CSR without values: ``ptr``, ``col``)."""
    count = 0
    for j in range(M.shape[1]):
        ptr[slot, j] = count
        for o in range(M.shape[2]):
            if M[slot, j, o] != 0.0:
                col[slot, count] = o
                count += 1
    ptr[slot, M.shape[1]] = count


@_jit
def _control_blocks(slot, c_s, ctrl_off, out_dev, s_ptr, s_col, blk_ptr, blk_ctrl, blk_count, parent):
    """The nonzeros of ``S = K A^-1 N`` by row, and the blocks of controls it couples.

    Row ``j`` of the Newton Jacobian ``I - S J`` is nonzero only at the controls of the
    devices whose outputs ``S[j]`` reaches, so the Jacobian is block diagonal after a
    permutation: controls joined by such entries (union-find) form a block, listed in
    ``blk_ctrl[slot, blk_ptr[slot, b]:blk_ptr[slot, b + 1]]``.  Independent channels of
    a board are separate blocks, and each Newton step solves ``blk_count[slot]`` small
    systems instead of one ``P x P`` one.
    """
    P = c_s.shape[1]
    _row_pattern(slot, c_s, s_ptr, s_col)
    for j in range(P):
        parent[j] = j
    for j in range(P):
        for k in range(s_ptr[slot, j], s_ptr[slot, j + 1]):
            d = out_dev[s_col[slot, k]]
            for c in range(ctrl_off[d], ctrl_off[d + 1]):
                a = j
                while parent[a] != a:
                    a = parent[a]
                b = c
                while parent[b] != b:
                    b = parent[b]
                if a != b:
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
    # every control's root (roots are the smallest member), then the blocks in root order
    for j in range(P):
        a = j
        while parent[a] != a:
            a = parent[a]
        parent[j] = a
    blocks = 0
    position = 0
    for root in range(P):
        if parent[root] != root:
            continue
        blk_ptr[slot, blocks] = position
        for j in range(root, P):
            if parent[j] == root:
                blk_ctrl[slot, position] = j
                position += 1
        blocks += 1
    blk_ptr[slot, blocks] = position
    blk_count[slot] = blocks


@_jit
def _newton_step(slot, Sm, dtot, ctrl_off, out_dev, s_ptr, s_col, blk_ptr, blk_ctrl, blk_count,
                 local_of, Jb, Fb, piv_small, Fv):
    """``Fv <- (I - S J)^-1 Fv``, block by block (see :func:`_control_blocks`); False if singular."""
    for b in range(blk_count[slot]):
        b0 = blk_ptr[slot, b]
        nb = blk_ptr[slot, b + 1] - b0
        for i in range(nb):
            local_of[blk_ctrl[slot, b0 + i]] = i
        for i in range(nb):
            j = blk_ctrl[slot, b0 + i]
            for m in range(nb):
                Jb[i, m] = 0.0
            for k in range(s_ptr[slot, j], s_ptr[slot, j + 1]):
                o = s_col[slot, k]
                weight = Sm[j, o]
                d = out_dev[o]
                c0 = ctrl_off[d]
                for m in range(ctrl_off[d + 1] - c0):
                    Jb[i, local_of[c0 + m]] -= weight * dtot[o, m]
            Jb[i, i] += 1.0
            Fb[i] = Fv[j]
        if nb == 1:
            if Jb[0, 0] == 0.0:
                return False
            Fb[0] = Fb[0] / Jb[0, 0]
        else:
            if not _lu_factor_leading(Jb, piv_small, nb):
                return False
            _lu_solve_leading(Jb, piv_small, Fb, nb)
        for i in range(nb):
            Fv[blk_ctrl[slot, b0 + i]] = Fb[i]
    return True


@_jit
def _factor(slot, a0, G, C, E, U, N, dyn, plus, minus, outs, c_key, c_pyv, c_pyz, c_puv, c_puz,
            c_s, c_yz, c_pov, c_poz, c_zo):
    """Factor ``A = G + a0 C`` and store the projections of ``A^-1 [E U N]`` for slot ``slot``.

    Projections on the dynamic unknowns (``dyn``), the ``P`` controls (``plus`` -
    ``minus``) and the saved outputs (``outs``); ``N`` has one column per device output.
    """
    n = G.shape[0]
    S = E.shape[1]
    r = U.shape[1]
    Q = N.shape[1]
    P = plus.shape[0]
    O = outs.shape[0]
    lu = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            lu[i, j] = G[i, j] + a0 * C[i, j]
    piv = np.empty(n, dtype=np.int64)
    if not _lu_factor(lu, piv):
        c_key[slot] = -1.0
        return False
    col = np.empty(n)
    for group in range(3):
        count = S if group == 0 else (r if group == 1 else Q)
        for m in range(count):
            for i in range(n):
                if group == 0:
                    col[i] = E[i, m]
                elif group == 1:
                    col[i] = U[i, m]
                else:
                    col[i] = N[i, m]
            _lu_solve(lu, piv, col)
            for d in range(r):
                v = col[dyn[d]]
                if group == 0:
                    c_pyv[slot, d, m] = v
                elif group == 1:
                    c_pyz[slot, d, m] = v
                else:
                    c_yz[slot, d, m] = v
            for j in range(P):
                v = 0.0
                if plus[j] >= 0:
                    v += col[plus[j]]
                if minus[j] >= 0:
                    v -= col[minus[j]]
                if group == 0:
                    c_puv[slot, j, m] = v
                elif group == 1:
                    c_puz[slot, j, m] = v
                else:
                    c_s[slot, j, m] = v
            for o in range(O):
                v = col[outs[o]]
                if group == 0:
                    c_pov[slot, o, m] = v
                elif group == 1:
                    c_poz[slot, o, m] = v
                else:
                    c_zo[slot, o, m] = v
    c_key[slot] = a0
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _affine(A, B, values, z, k):
    """Row ``k`` of ``A @ values + B @ z`` (a projection of the source and history terms)."""
    s = 0.0
    for m in range(values.shape[0]):
        s += A[k, m] * values[m]
    for m in range(z.shape[0]):
        s += B[k, m] * z[m]
    return s


@_jit
def _snap(h, h_max):
    """Largest h_max / 2**k not above h."""
    if h >= h_max:
        return h_max
    k = math.ceil(math.log2(h_max / h) - 1e-12)
    return h_max * 2.0 ** (-k)


# ------------------------------------------------------------------ linear-solve strategies
# Each strategy is three compiled callees of the time loop: factor A = G + a0 C into a
# cache slot (1 done, 0 singular, 2 the host factors), predict the dynamic unknowns and
# controls of x_lin = A^-1 (E values + U z), and give saved output o of x_lin.  The
# projections of A^-1 N (c_s, c_yz, c_zo) are the same arrays for both.

@numba.njit(cache=True, nogil=True, inline="always")
def _dense_factor(linear, slot, a0, c_key, c_s, c_yz, c_zo):
    """Dense LU of ``A`` and the projections of ``A^-1 [E U N]`` (``r^2`` memory per slot)."""
    G, C, E, U, N, dyn, plus, minus, outs, c_pyv, c_pyz, c_puv, c_puz, c_pov, c_poz = linear
    if _factor(slot, a0, G, C, E, U, N, dyn, plus, minus, outs, c_key, c_pyv, c_pyz, c_puv, c_puz,
               c_s, c_yz, c_pov, c_poz, c_zo):
        return 1
    return 0


@numba.njit(cache=True, nogil=True, inline="always")
def _dense_predict(linear, slot, values, z, y_new, u_lin):
    """``y_new`` and ``u_lin`` from the stored projections of ``A^-1 E`` and ``A^-1 U``."""
    pyv = linear[9][slot]
    pyz = linear[10][slot]
    puv = linear[11][slot]
    puz = linear[12][slot]
    for d in range(y_new.shape[0]):
        y_new[d] = _affine(pyv, pyz, values, z, d)
    for j in range(u_lin.shape[0]):
        u_lin[j] = _affine(puv, puz, values, z, j)


@numba.njit(cache=True, nogil=True, inline="always")
def _dense_output(linear, slot, values, z, o):
    """Saved output ``o`` of ``x_lin`` from the stored projections."""
    return _affine(linear[13][slot], linear[14][slot], values, z, o)


@numba.njit(cache=True, nogil=True, inline="always")
def _sparse_factor(linear, slot, a0, c_key, c_s, c_yz, c_zo):
    """SuperLU runs in the host (:mod:`circuitlab.analysis.tran_sparse`): ask for it."""
    return 2


@_jit
def _sparse_solve(slot, b, x, w, Lp, Li, Lv, Up, Ui, Uv, Ud, perm_r, perm_c):
    """``x = A^-1 b`` with slot ``slot``'s SuperLU factors ``Pr A Pc = L U``.

    ``L`` (unit diagonal not stored) and ``U`` (diagonal in ``Ud``) are strictly
    triangular CSC arrays whose column pointers ``Lp[slot]`` / ``Up[slot]`` index
    the concatenated ``Li``/``Lv`` and ``Ui``/``Uv`` of every slot.
    """
    n = b.shape[0]
    pr = perm_r[slot]
    for i in range(n):
        w[pr[i]] = b[i]
    lp = Lp[slot]
    for j in range(n):
        v = w[j]
        if v != 0.0:
            for k in range(lp[j], lp[j + 1]):
                w[Li[k]] -= Lv[k] * v
    up = Up[slot]
    ud = Ud[slot]
    for j in range(n - 1, -1, -1):
        v = w[j] / ud[j]
        w[j] = v
        if v != 0.0:
            for k in range(up[j], up[j + 1]):
                w[Ui[k]] -= Uv[k] * v
    pc = perm_c[slot]
    for i in range(n):
        x[i] = w[pc[i]]


@numba.njit(cache=True, nogil=True, inline="always")
def _sparse_predict(linear, slot, values, z, y_new, u_lin):
    """``x_lin = A^-1 (E values + U z)`` by sparse triangular solves; its ``y`` and controls."""
    (Lp, Li, Lv, Up, Ui, Uv, Ud, perm_r, perm_c, Ep, Ei, Ev, Cp, Ci, Cv, dyn, plus, minus, outs,
     x_lin, b, w) = linear
    for i in range(b.shape[0]):
        b[i] = 0.0
    for m in range(values.shape[0]):
        v = values[m]
        for k in range(Ep[m], Ep[m + 1]):
            b[Ei[k]] += Ev[k] * v
    for d in range(z.shape[0]):
        v = z[d]
        for k in range(Cp[d], Cp[d + 1]):
            b[Ci[k]] += Cv[k] * v
    _sparse_solve(slot, b, x_lin, w, Lp, Li, Lv, Up, Ui, Uv, Ud, perm_r, perm_c)
    for d in range(y_new.shape[0]):
        y_new[d] = x_lin[dyn[d]]
    for j in range(u_lin.shape[0]):
        v = 0.0
        if plus[j] >= 0:
            v += x_lin[plus[j]]
        if minus[j] >= 0:
            v -= x_lin[minus[j]]
        u_lin[j] = v


@numba.njit(cache=True, nogil=True, inline="always")
def _sparse_output(linear, slot, values, z, o):
    """Saved output ``o`` of ``x_lin`` (solved by :func:`_sparse_predict` this step)."""
    return linear[19][linear[18][o]]


#: the callees of each strategy, by strategy number
_STRATEGIES = {
    0: {"_linear_factor": _dense_factor, "_linear_predict": _dense_predict,
        "_linear_output": _dense_output},
    1: {"_linear_factor": _sparse_factor, "_linear_predict": _sparse_predict,
        "_linear_output": _sparse_output},
}


def _make_entries(fingerprint: int):
    """The two entry points with flat argument lists (what setup.py compiles ahead of time).

    Each packs its strategy's arrays into the ``linear`` tuple of the time loop
    (``_loop_dense`` / ``_loop_sparse`` in the namespace :func:`_build` binds).
    """

    def run(
        G, C, E, U, N, dyn, plus, minus, kinds, dev_par, ctrl_off, out_off, lte_port, gref, gref_ctrl,
        src_kind, src_par, src_off, src_len, src_reset, pwl_t, pwl_v, src_cursor,
        abstol_dyn, opts, iopts,
        fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
        c_key, c_pyv, c_pyz, c_puv, c_puz, c_s, c_yz, c_pov, c_poz, c_zo,
        out_t, out_v, outs, t_chunk,
    ):
        """The time loop on dense factors: each slot keeps the projections of ``A^-1 [E U N]``
        on the dynamic unknowns (``c_pyv``, ``c_pyz``, ``c_yz``), the controls (``c_puv``,
        ``c_puz``, ``c_s``) and the saved outputs (``c_pov``, ``c_poz``, ``c_zo``)."""
        if fingerprint < 0:  # never: ties the compiled code (and its cache) to the sources
            return ST_SINGULAR
        return _loop_dense(
            (G, C, E, U, N, dyn, plus, minus, outs, c_pyv, c_pyz, c_puv, c_puz, c_pov, c_poz),
            kinds, dev_par, ctrl_off, out_off, lte_port, gref, gref_ctrl,
            src_kind, src_par, src_off, src_len, src_reset, pwl_t, pwl_v, src_cursor,
            abstol_dyn, opts, iopts, fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
            c_key, c_s, c_yz, c_zo, out_t, out_v, t_chunk)

    def run_sparse(
        Lp, Li, Lv, Up, Ui, Uv, Ud, perm_r, perm_c, Ep, Ei, Ev, Cp, Ci, Cv, dyn, plus, minus,
        kinds, dev_par, ctrl_off, out_off, lte_port, gref, gref_ctrl,
        src_kind, src_par, src_off, src_len, src_reset, pwl_t, pwl_v, src_cursor,
        abstol_dyn, opts, iopts,
        fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
        c_key, c_s, c_yz, c_zo, x_lin, b, w,
        out_t, out_v, outs, t_chunk,
    ):
        """The time loop on sparse factors (memory grows with their nonzeros, not ``n^2``).

        Slot ``k`` holds SuperLU's factors of ``A`` (see :func:`_sparse_solve`); ``E``
        (sources) and ``C[:, dyn]`` are CSC arrays (``Ep``/``Ei``/``Ev``,
        ``Cp``/``Ci``/``Cv``); ``x_lin``, ``b`` and ``w`` are length-``n`` work vectors.
        Returns ``STATUS.FACTOR`` when a slot must be factored by the host.
        """
        if fingerprint < 0:  # never: ties the compiled code (and its cache) to the sources
            return ST_SINGULAR
        return _loop_sparse(
            (Lp, Li, Lv, Up, Ui, Uv, Ud, perm_r, perm_c, Ep, Ei, Ev, Cp, Ci, Cv, dyn, plus, minus,
             outs, x_lin, b, w),
            kinds, dev_par, ctrl_off, out_off, lte_port, gref, gref_ctrl,
            src_kind, src_par, src_off, src_len, src_reset, pwl_t, pwl_v, src_cursor,
            abstol_dyn, opts, iopts, fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
            c_key, c_s, c_yz, c_zo, out_t, out_v, t_chunk)

    return run, run_sparse


def _make_loop(fingerprint: int, strategy: int):
    """The time loop, generic over its linear-solve strategy (``strategy`` 0 dense, 1 sparse).

    Plain Python: :func:`_build` compiles it with ``_linear_factor``,
    ``_linear_predict`` and ``_linear_output`` bound to the strategy's compiled
    callees (:func:`_dense_factor` ... or :func:`_sparse_factor` ...).  Step control,
    integration, LTE, breakpoints and the device Newton are this one function for
    both; ``strategy`` in the closure keys numba's disk cache of each build apart.
    """

    def loop(
        linear, kinds, dev_par, ctrl_off, out_off, lte_port, gref, gref_ctrl,
        src_kind, src_par, src_off, src_len, src_reset, pwl_t, pwl_v, src_cursor,
        abstol_dyn, opts, iopts,
        fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
        c_key, c_s, c_yz, c_zo,
        out_t, out_v, t_chunk,
    ):
        """Advance the transient from ``fstate[F_T]`` to ``t_chunk`` (or the stop time).

        ``linear`` is the strategy's tuple of arrays (the factors or projections of
        ``A = G + a0 C`` per cache slot, see :func:`run` and :func:`run_sparse`).
        Device ``d`` (kind ``kinds[d]``, parameter row ``dev_par[d]``) owns controls
        ``ctrl_off[d]:ctrl_off[d + 1]`` and outputs ``out_off[d]:out_off[d + 1]``
        (columns of ``N``).  ``G`` already holds a reference conductance ``gref[o]``
        across the control ``gref_ctrl[o]`` of each junction output ``o``
        (subtracted again from the device current), so that ``A`` stays regular
        when nodes hang between diodes only.

        The state is reduced to the dynamic unknowns ``y = x[dyn]`` (the columns
        of ``C`` that are not zero, so that ``C x = U y``), their derivatives
        ``ydot``, the control voltages and the output charges.  Per cache slot,
        ``c_s`` = ``K A^-1 N`` (controls), ``c_yz`` = ``(A^-1 N)[dyn]`` and ``c_zo`` =
        ``(A^-1 N)[outs]``.

        ``opts`` = [reltol, vntol, trtol, h_max, h_min, t_stop, abstol, newton_reltol,
        newton_vntol]; ``iopts`` = [method (0 trapezoidal, 1 BDF2), max Newton iterations,
        1 when a device has an ``accept`` hook (optional)].
        Returns a :class:`STATUS` code (``FACTOR``: the sparse strategy asks its host
        to factor ``A`` for ``fstate[F_FACTOR_A0]`` into slot ``istate[I_FACTOR_SLOT]``).
        """
        if fingerprint < 0 or strategy < 0:  # never: ties the compiled code (and its cache)
            return ST_SINGULAR
        S_count = src_kind.shape[0]
        r = y_hist.shape[1]
        P = u_hist.shape[1]
        Q = iq.shape[0]
        D = kinds.shape[0]
        max_nc = 1
        max_no = 1
        for d in range(D):
            if ctrl_off[d + 1] - ctrl_off[d] > max_nc:
                max_nc = ctrl_off[d + 1] - ctrl_off[d]
            if out_off[d + 1] - out_off[d] > max_no:
                max_no = out_off[d + 1] - out_off[d]
        reltol = opts[0]
        trtol = opts[2]
        h_max = opts[3]
        h_min = opts[4]
        t_stop = opts[5]
        newton_reltol = opts[7]
        newton_vntol = opts[8]
        method = iopts[0]
        max_newton = iopts[1]
        # whether any device keeps a state (an accept hook): circuits without one skip the calls
        has_state = iopts.shape[0] > 2 and iopts[2] != 0
        K = c_key.shape[0]
        n_out = out_v.shape[1]
        cap = out_t.shape[0]

        values = np.empty(S_count)
        z = np.empty(r)
        y_new = np.empty(r)
        u_lin = np.empty(P)
        u = np.empty(P)
        hq = np.empty(Q)
        ctot = np.zeros(Q)
        dtot = np.zeros((Q, max_nc))
        qv = np.zeros(Q)
        Fv = np.empty(P)
        Fb = np.empty(P)
        Jb = np.empty((P, P))
        dev_c = np.zeros(max_no)
        dev_g = np.zeros((max_no, max_nc))
        dev_q = np.zeros(max_no)
        dev_cq = np.zeros((max_no, max_nc))
        u_try = np.empty(max_nc)
        u_prev = np.empty(max_nc)
        u_out = np.empty(max_nc)
        piv_small = np.empty(P, dtype=np.int64)
        which = np.empty(1, dtype=np.int64)
        # the sparsity of S and the blocks of controls it couples, per cache slot
        out_dev = np.zeros(Q, dtype=np.int64)
        for d in range(D):
            for o in range(out_off[d], out_off[d + 1]):
                out_dev[o] = d
        s_ptr = np.zeros((K, P + 1), dtype=np.int64)
        s_col = np.zeros((K, P * Q), dtype=np.int64)
        blk_ptr = np.zeros((K, P + 1), dtype=np.int64)
        blk_ctrl = np.zeros((K, P), dtype=np.int64)
        blk_count = np.zeros(K, dtype=np.int64)
        local_of = np.zeros(P, dtype=np.int64)
        y_ptr = np.zeros((K, r + 1), dtype=np.int64)
        y_col = np.zeros((K, r * Q), dtype=np.int64)
        if P > 0:
            for k in range(K):
                if c_key[k] > 0.0:
                    _control_blocks(k, c_s, ctrl_off, out_dev, s_ptr, s_col, blk_ptr, blk_ctrl,
                                    blk_count, local_of)
                    _row_pattern(k, c_yz, y_ptr, y_col)

        t = fstate[F_T]
        eps_t = 1e-12 * h_max
        while True:
            if t >= t_stop - eps_t:
                fstate[F_T] = t
                return ST_DONE
            if t >= t_chunk - eps_t:
                fstate[F_T] = t
                return ST_CHUNK
            if istate[I_OUT_COUNT] >= cap:
                fstate[F_T] = t
                return ST_FULL
            # ---------------------------------------------------------- step size
            h = fstate[F_H_NEXT]
            if h > h_max:
                h = h_max
            h_proposed = h
            bp = fstate[F_NEXT_BREAK]
            if bp <= t + eps_t:
                bp = _next_breakpoint(t + eps_t, src_kind, src_par, pwl_t, src_off, src_len,
                                      src_reset, which)
                fstate[F_NEXT_BREAK] = bp
                istate[I_BREAKPOINT_SOURCE] = which[0]
            target = t_stop
            if bp < target:
                target = bp
            landing = False
            h_matrix = h
            remaining = target - t
            if remaining <= h * (1.0 + 1e-9):
                h = remaining
                landing = True
                if abs(h - h_matrix) > 1e-9 * h_matrix:
                    h_matrix = h
            elif remaining < 1.5 * h and target == bp:
                # avoid a sliver of a step just before the breakpoint
                h = 0.5 * remaining
                h_matrix = h
            if h < h_min and not landing:
                fstate[F_FAIL_TIME] = t
                return ST_TOO_SMALL
            # ------------------------------------------------------- coefficients
            restart = istate[I_RESTART] == 1 or istate[I_HISTORY] < 1
            history = istate[I_HISTORY]
            a1 = 0.0
            a2 = 0.0
            use_bdf2 = False
            if restart:
                a0 = 1.0 / h_matrix
            elif method == 0:
                a0 = 2.0 / h_matrix
            else:
                if history >= 2:
                    use_bdf2 = True
                    omega = h_matrix / h_hist[0]
                    a0 = (1.0 + 2.0 * omega) / (h_matrix * (1.0 + omega))
                    a1 = -(1.0 + omega) / h_matrix
                    a2 = omega * omega / (h_matrix * (1.0 + omega))
                else:
                    a0 = 1.0 / h_matrix
                    restart = True
            # --------------------------------------------------- factorization
            slot = -1
            for k in range(K):
                if c_key[k] == a0:
                    slot = k
                    break
            if slot < 0:
                slot = istate[I_CACHE_NEXT]
                istate[I_CACHE_NEXT] = (slot + 1) % K
                istate[I_FACTORIZATIONS] += 1
                done = _linear_factor(linear, slot, a0, c_key, c_s, c_yz, c_zo)
                if done == 0:
                    fstate[F_FAIL_TIME] = t
                    return ST_SINGULAR
                if done == 2:  # the host factors (and sets c_key[slot]); the step restarts
                    fstate[F_FACTOR_A0] = a0
                    istate[I_FACTOR_SLOT] = slot
                    fstate[F_T] = t
                    return ST_FACTOR
                if P > 0:
                    _control_blocks(slot, c_s, ctrl_off, out_dev, s_ptr, s_col, blk_ptr, blk_ctrl,
                                    blk_count, local_of)
                    _row_pattern(slot, c_yz, y_ptr, y_col)
            # --------------------------------------------- sources and history
            t_new = t + h
            if landing and target == bp:
                t_new = bp
            elif landing:
                t_new = t_stop
            for k in range(S_count):
                values[k] = _source_value(k, t_new, src_kind, src_par, pwl_t, pwl_v, src_off,
                                          src_len, src_cursor)
            if use_bdf2:
                for d in range(r):
                    z[d] = -(a1 * y_hist[0, d] + a2 * y_hist[1, d])
            elif restart:
                for d in range(r):
                    z[d] = a0 * y_hist[0, d]
            else:
                for d in range(r):
                    z[d] = a0 * y_hist[0, d] + ydot[d]
            _linear_predict(linear, slot, values, z, y_new, u_lin)
            # ----------------------------------------------- nonlinear devices
            iterations = 0
            if P > 0:
                for o in range(Q):
                    # charge history
                    if use_bdf2:
                        hq[o] = a1 * q_hist[0, o] + a2 * q_hist[1, o]
                    elif restart:
                        hq[o] = -a0 * q_hist[0, o]
                    else:
                        hq[o] = -a0 * q_hist[0, o] - iq[o]
                for j in range(P):
                    # predictor: linear extrapolation of the control voltage
                    if history >= 2 and not restart:
                        u[j] = u_hist[0, j] + (u_hist[0, j] - u_hist[1, j]) * h / h_hist[0]
                    else:
                        u[j] = u_hist[0, j]
                Sm = c_s[slot]
                converged = False
                for it in range(max_newton):
                    iterations += 1
                    for d in range(D):
                        c0 = ctrl_off[d]
                        o0 = out_off[d]
                        nc = ctrl_off[d + 1] - c0
                        no = out_off[d + 1] - o0
                        # the controls are copied, not sliced: a view costs a reference count
                        for m in range(nc):
                            u_try[m] = u[c0 + m]
                        _evaluate_device(kinds[d], u_try, dev_par[d], dev_c, dev_g, dev_q, dev_cq)
                        for k in range(no):
                            o = o0 + k
                            local = gref_ctrl[o] - c0
                            u_ref = 0.0
                            if gref_ctrl[o] >= 0:
                                u_ref = u[gref_ctrl[o]]
                            ctot[o] = dev_c[k] - gref[o] * u_ref + a0 * dev_q[k] + hq[o]
                            for m in range(nc):
                                if m == local:
                                    dtot[o, m] = dev_g[k, m] - gref[o] + a0 * dev_cq[k, m]
                                else:
                                    dtot[o, m] = dev_g[k, m] + a0 * dev_cq[k, m]
                            qv[o] = dev_q[k]
                    small = True
                    for j in range(P):
                        s = u[j] - u_lin[j]
                        for k in range(s_ptr[slot, j], s_ptr[slot, j + 1]):
                            s -= Sm[j, s_col[slot, k]] * ctot[s_col[slot, k]]
                        Fv[j] = -s
                        if not (abs(s) <= newton_reltol * abs(u[j]) + newton_vntol):
                            small = False
                    if small:
                        converged = True
                        break
                    if not _newton_step(slot, Sm, dtot, ctrl_off, out_dev, s_ptr, s_col, blk_ptr,
                                        blk_ctrl, blk_count, local_of, Jb, Fb, piv_small, Fv):
                        break
                    finite = True
                    for j in range(P):
                        if not math.isfinite(u[j] + Fv[j]):
                            finite = False
                            break
                    if not finite:
                        break
                    for d in range(D):
                        c0 = ctrl_off[d]
                        nc = ctrl_off[d + 1] - c0
                        for m in range(nc):
                            u_try[m] = u[c0 + m] + Fv[c0 + m]
                            u_prev[m] = u[c0 + m]
                        _limit_device(kinds[d], u_try, u_prev, dev_par[d], u_out)
                        for m in range(nc):
                            u[c0 + m] = u_out[m]
                istate[I_NEWTON] += iterations
                if not converged:
                    istate[I_REJECTED] += 1
                    worst = 0
                    worst_value = -1.0
                    for j in range(P):
                        value = abs(Fv[j]) if math.isfinite(Fv[j]) else math.inf
                        if value > worst_value:
                            worst_value = value
                            worst = j
                    istate[I_FAIL_PORT] = worst
                    istate[I_FAIL_UNKNOWN] = -1
                    if h / 8.0 < h_min:
                        fstate[F_FAIL_TIME] = t
                        return ST_TOO_SMALL
                    fstate[F_H_NEXT] = _snap(h / 8.0, h_max)
                    continue
                yz = c_yz[slot]
                for d in range(r):
                    s = y_new[d]
                    for k in range(y_ptr[slot, d], y_ptr[slot, d + 1]):
                        s += yz[d, y_col[slot, k]] * ctot[y_col[slot, k]]
                    y_new[d] = s
            # --------------------------------------------------- finite check
            finite = True
            for d in range(r):
                if not math.isfinite(y_new[d]):
                    finite = False
                    istate[I_FAIL_UNKNOWN] = d
                    istate[I_FAIL_PORT] = -1
                    break
            if not finite:
                istate[I_REJECTED] += 1
                if h / 8.0 < h_min:
                    fstate[F_FAIL_TIME] = t
                    return ST_TOO_SMALL
                fstate[F_H_NEXT] = _snap(h / 8.0, h_max)
                continue
            # ---------------------------------------------------------- LTE
            factor = 2.0
            if not restart and history >= 3:
                h1 = h
                h2 = h_hist[0]
                h3 = h_hist[1]
                i1 = 1.0 / h1
                i2 = 1.0 / h2
                i3 = 1.0 / h3
                i12 = 1.0 / (h1 + h2)
                i23 = 1.0 / (h2 + h3)
                i123 = 1.0 / (h1 + h2 + h3)
                if use_bdf2:
                    coefficient = (2.0 / 9.0) * 6.0 * h1 * h1 * h1 * i123
                else:
                    coefficient = (1.0 / 12.0) * 6.0 * h1 * h1 * h1 * i123
                err = 0.0
                worst_i = -1
                for d in range(r + P):
                    if d < r:
                        xa = y_new[d]
                        xb = y_hist[0, d]
                        xc = y_hist[1, d]
                        xd = y_hist[2, d]
                        absolute = abstol_dyn[d]
                    else:
                        j = d - r
                        if lte_port[j] == 0:
                            continue
                        xa = u[j]
                        xb = u_hist[0, j]
                        xc = u_hist[1, j]
                        xd = u_hist[2, j]
                        absolute = opts[1]
                    d2a = ((xa - xb) * i1 - (xb - xc) * i2) * i12
                    d2b = ((xb - xc) * i2 - (xc - xd) * i3) * i23
                    lte = coefficient * (d2a - d2b)
                    ax = abs(xa)
                    bx = abs(xb)
                    tol = trtol * (reltol * (ax if ax > bx else bx) + absolute)
                    ratio = abs(lte) / tol
                    if ratio > err:
                        err = ratio
                        worst_i = d
                if err > 1.0:
                    factor = 0.9 * err ** (-1.0 / 3.0)
                    if factor < 0.125:
                        factor = 0.125
                    h_try = _snap(h * factor, h_max)
                    if h_try >= h:
                        h_try = _snap(h * 0.5, h_max)
                    istate[I_REJECTED] += 1
                    istate[I_LTE_REJECTED] += 1
                    if h_try < h_min:
                        fstate[F_FAIL_TIME] = t
                        istate[I_FAIL_UNKNOWN] = worst_i
                        istate[I_FAIL_PORT] = -1
                        return ST_TOO_SMALL
                    fstate[F_H_NEXT] = h_try
                    continue
                if err > 0.0:
                    factor = 0.9 * err ** (-1.0 / 3.0)
                    if factor > 2.0:
                        factor = 2.0
            # --------------------------------------------------------- accept
            for o in range(Q):
                iq[o] = a0 * qv[o] + hq[o]
                q_hist[1, o] = q_hist[0, o]
                q_hist[0, o] = qv[o]
            for j in range(P):
                u_hist[2, j] = u_hist[1, j]
                u_hist[1, j] = u_hist[0, j]
                u_hist[0, j] = u[j]
            if has_state:  # state memory of the devices that keep one (switches)
                for d in range(D):
                    c0 = ctrl_off[d]
                    _accept_device(kinds[d], u[c0:ctrl_off[d + 1]], dev_par[d])
            for d in range(r):
                if use_bdf2:
                    ydot[d] = a0 * y_new[d] + a1 * y_hist[0, d] + a2 * y_hist[1, d]
                elif restart:
                    ydot[d] = a0 * (y_new[d] - y_hist[0, d])
                else:
                    ydot[d] = a0 * (y_new[d] - y_hist[0, d]) - ydot[d]
                y_hist[2, d] = y_hist[1, d]
                y_hist[1, d] = y_hist[0, d]
                y_hist[0, d] = y_new[d]
            h_hist[1] = h_hist[0]
            h_hist[0] = h
            if istate[I_HISTORY] < 3:
                istate[I_HISTORY] += 1
            istate[I_RESTART] = 0
            istate[I_ACCEPTED] += 1
            t = t_new
            fstate[F_T] = t
            k_out = istate[I_OUT_COUNT]
            out_t[k_out] = t
            zo = c_zo[slot]
            for o in range(n_out):
                s = _linear_output(linear, slot, values, z, o)
                for m in range(Q):
                    s += zo[o, m] * ctot[m]
                out_v[k_out, o] = s
            istate[I_OUT_COUNT] = k_out + 1
            # --------------------------------------------------- next step size
            h_next = h * factor
            if h_next > h_max:
                h_next = h_max
            if landing and target == bp:
                if istate[I_BREAKPOINT_SOURCE] == 1:
                    istate[I_RESTART] = 1
                    istate[I_HISTORY] = 1
                fstate[F_NEXT_BREAK] = _next_breakpoint(t + eps_t, src_kind, src_par, pwl_t, src_off,
                                                        src_len, src_reset, which)
                if istate[I_RESTART] == 1:
                    # SPICE: the step after a breakpoint is at most a tenth of the step
                    # proposed before it and of the distance to the next breakpoint
                    limit = 0.1 * h_proposed
                    gap = fstate[F_NEXT_BREAK] - t
                    if 0.1 * gap < limit:
                        limit = 0.1 * gap
                    if h_next > limit:
                        h_next = limit
                istate[I_BREAKPOINT_SOURCE] = which[0]
            if h_next < h_max:
                h_next = _snap(h_next, h_max)
            fstate[F_H_NEXT] = h_next
            fstate[F_H_PREV] = h

    return loop


_built: dict[int, tuple] = {}


def _build(modules):
    """The dense and sparse entry points compiled for the device modules ``modules``, memoized."""
    fingerprint = _dependency_fingerprint(modules)
    if fingerprint in _built:
        return _built[fingerprint]
    namespace = dict(globals())
    namespace.update(_dispatch_namespace(modules))
    evaluate_device, limit_device, accept_device = _make_dispatch(fingerprint)
    namespace["_evaluate_device"] = _rebind(evaluate_device, namespace)
    namespace["_limit_device"] = _rebind(limit_device, namespace)
    namespace["_accept_device"] = _rebind(accept_device, namespace)
    for strategy, name in ((0, "_loop_dense"), (1, "_loop_sparse")):
        strategy_namespace = dict(namespace)
        strategy_namespace.update(_STRATEGIES[strategy])
        namespace[name] = _rebind(_make_loop(fingerprint, strategy), strategy_namespace)
    dense, sparse = (_rebind(entry, namespace) for entry in _make_entries(fingerprint))
    _built[fingerprint] = (dense, sparse)
    return dense, sparse


def run_for(modules, *, sparse: bool = False):
    """The time loop (arguments of :data:`run`) for a registry of device modules (a plug-in added).

    Parameters
    ----------
    modules, sparse
        Device modules in kind order (``tuple(circuitlab.devices.DEVICES.values())``); the loop
        on sparse factors (:data:`run_sparse`) instead of dense ones.

    Examples
    --------
    >>> from circuitlab import devices
    >>> run_for(tuple(devices.DEVICES[name] for name in devices.BUILTIN)) is run  # memoized by source fingerprint
    True
    """
    return _build(tuple(modules))[1 if sparse else 0]


#: the time loops for the built-in devices (the ones setup.py compiles ahead of time)
run, run_sparse = _build(tuple(_devices.DEVICES[name] for name in _devices.BUILTIN))
