"""Many samples of the robot loop at once, while nothing can change: the loop's fast path.

Noise-free, on an affine contact model, a sample interval of one mode and
one contact region is a linear map of the loop's augmented state (plant,
filter, delay line). :class:`Block` takes powers of that map to step many
samples at once, and stops short at the first sample where a decision could
change (a guard's margin within reach) so that the sample-by-sample loop
takes over there. The run is the same to rounding. Powers and tail data of
a piece are memoised, keyed by everything the map depends on.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from hybridforce.core.closed_form import affine_states, extremes
from hybridforce.core.model import Flow

__all__ = ["MAX_BLOCK_STATE", "Block", "block_restore", "block_state"]

#: The largest block state (position, velocity, filter and delay line) the fast path takes:
#: its maps are (n + 1)^2 numbers, so a long delay line or moving average is left to the
#: scalar path (a delay of 1e4 samples made 800 MB maps).
MAX_BLOCK_STATE = 256


#: Per-piece data of :class:`Block` (maps, powers, eigen-structure, tail functionals), shared
#: by the runs of a study: a memo of pure functions of the block's fingerprint and the piece,
#: dropped whole when it grows past _MEMO_MAX entries.
_MEMO: dict = {}
_MEMO_MAX = 512


def _memo_put(key, value) -> None:
    if key not in _MEMO and len(_MEMO) >= _MEMO_MAX:
        _MEMO.clear()
    _MEMO[key] = value


def _memo(key, build):
    got = _MEMO.get(key, _MEMO)
    if got is _MEMO:
        if len(_MEMO) >= _MEMO_MAX:
            _MEMO.clear()
        got = _MEMO[key] = build()
    return got


class Block:
    """Advance a noise-free run many samples at a time while its piece cannot change.

    Between events (a switch of q, a change of saturation, a surface crossing)
    the sampled loop on an affine surface is an affine map z -> A z + c of
    the augmented state z = (x1, x2, filter state, the commands still in the
    delay line). Its powers (cached per piece, by doubling) give the next K
    samples in one matrix product. The block is kept up to the first sample
    where anything could happen: the law would switch, the saturation would
    change, a guard of the region could be reached inside an interval (its
    derivative turns from + to - there, or the interval ends past it), the
    state is not finite, or the early stop would fire. That sample, and the
    next few, run on the scalar path, which handles events exactly. Interior
    maxima of f_c and x1 inside accepted intervals are found in closed form,
    as on the scalar path, so the metrics are the same to rounding. A piece whose
    map grows (spectral radius above 1) is left to the scalar path: its powers
    would amplify their own rounding.

    :meth:`tail` ends a run whose converging piece provably cannot change
    anything any more, in closed form (docs/method.md, section 12). The maps,
    powers and tail data of a piece are memoised in ``_MEMO`` under the
    block's fingerprint ``fp`` (everything they depend on), so the runs of a
    study share them.
    """

    K_MIN, K_MAX = 16, 2048

    def __init__(self, plant, sw, ctrl, robot, rate, d_whole, d_frac, sensor):
        self.plant, self.sw, self.ctrl = plant, sw, ctrl
        self.m, self.h = robot.mass, 1.0 / rate
        self.bias, self.u_max = robot.bias, robot.u_max
        self.d_whole, self.d_frac = d_whole, d_frac
        self.kind = sensor.kind
        self.a = sensor.a
        self.N = sensor.n
        self.L = d_whole + (1 if d_frac > 0.0 else 0)  # past commands in the state
        self.nf = {"none": 0, "lowpass": 1, "moving-average": self.N - 1}[self.kind]
        self.n = 2 + self.nf + self.L
        self.law_levels = sw.decision_levels
        # everything the piece maps depend on (the memo's key, with the piece)
        self.fp = (
            type(plant.model).__name__, plant.kc, plant.bc, self.m, self.h, self.bias, self.u_max,
            d_whole, d_frac, self.kind, self.a, self.N, tuple(sorted(ctrl.items())),
            tuple(sw.decision_levels(q) for q in sorted(ctrl)),
        )  # fmt: skip
        # the longest block: K_MAX, or fewer powers of a large state (at most ~4 MB of them)
        self.k_max = int(max(self.K_MIN, min(self.K_MAX, 5e5 / (self.n + 1) ** 2)))
        self.K = 1024
        self.cut = False  # the last block stopped short, at a sample where something happens
        self.key = None  # the piece of the last block
        self.usable = plant.affine and self.nf <= 32 and self.n <= MAX_BLOCK_STATE

    # -- the step of one piece, on columns of states ---------------------

    def _parts(self):
        if self.d_frac > 0.0:
            return ((self.d_frac, self.d_whole), (self.h - self.d_frac, self.d_whole - 1))
        return ((self.h, self.d_whole - 1),)

    def _measure(self, Z, q, contact, sat):
        """Measured force, u before saturation and the command sent, for states Z (n, m)."""
        pl = self.plant
        x1, x2 = Z[0], Z[1]
        f = pl.kc * x1 + pl.bc * x2 if contact else np.zeros_like(x1)
        raw = f + self.bias
        if self.kind == "lowpass":
            fm = Z[2] + self.a * (raw - Z[2])
        elif self.kind == "moving-average":
            fm = (raw + Z[2 : 2 + self.nf].sum(axis=0)) / self.N
        else:
            fm = raw
        ulin = np.asarray(self.ctrl[q](x1, x2, fm), dtype=float) + 0.0 * x1
        u = ulin if sat == 0 else np.full_like(ulin, sat * self.u_max)
        return f, raw, fm, ulin, u

    def _applied(self, Z, u, lag):
        """The command acting in a part: u_(k - lag - 1) from the delay line (lag -1: u_k)."""
        if lag < 0:
            return u
        return Z[2 + self.nf + lag]

    def _step(self, Z, q, side, contact, sat):
        """One sample of the piece for every column of Z (the affine map, evaluated)."""
        f, raw, fm, ulin, u = self._measure(Z, q, contact, sat)
        kk, dd = (self.plant.kc / self.m, self.plant.bc / self.m) if contact else (0.0, 0.0)
        x1, x2 = Z[0], Z[1]
        for dur, lag in self._parts():
            x1, x2 = affine_states(kk, dd, self._applied(Z, u, lag) / self.m, x1, x2, dur)
        out = np.empty_like(Z)
        out[0], out[1] = x1, x2
        if self.kind == "lowpass":
            out[2] = fm
        elif self.kind == "moving-average" and self.nf:
            out[2] = raw
            out[3 : 2 + self.nf] = Z[2 : 1 + self.nf]
        if self.L:
            base = 2 + self.nf
            out[base] = u
            out[base + 1 : base + self.L] = Z[base : base + self.L - 1]
        return out

    def _map(self, key):
        """(A, c) of the piece ``key``: one sample is z -> A z + c (memoised)."""

        def build():
            n = self.n
            E = np.vstack([np.zeros((1, n)), np.eye(n)]).T  # columns: 0, e_1, ..., e_n
            S = self._step(E, *key)
            c = S[:, 0]
            return S[:, 1:] - c[:, None], c

        return _memo((self.fp, key, "map"), build)

    def _eig(self, key):
        """Eigenvalues and eigenvectors of the piece's A (memoised)."""
        return _memo((self.fp, key, "eig"), lambda: np.linalg.eig(self._map(key)[0]))

    def _modal(self, key):
        """Eigen-structure of a converging piece, or None (memoised).

        A dict with lam, V (A = V diag(lam) V^-1), Vinv, rho = max |lam|, cond
        (the condition number of V) and the fixed point z*; None when A has an
        eigenvalue on or outside the unit circle, or V is singular.
        """

        def build():
            A, c = self._map(key)
            lam, V = self._eig(key)
            rho = float(max(abs(lam)))
            if not np.all(np.isfinite(lam)) or rho >= 1.0 - 1e-12:
                return None
            try:
                Vinv = np.linalg.inv(V)
            except np.linalg.LinAlgError:
                return None
            # Frobenius norms: an upper bound of the 2-norm condition number, without an SVD
            with np.errstate(over="ignore", invalid="ignore"):
                cond = float(np.linalg.norm(V) * np.linalg.norm(Vinv))
            if not cond < 1e12:
                return None
            zstar = np.linalg.solve(np.eye(self.n) - A, c)
            return {"lam": lam, "V": V, "Vinv": Vinv, "rho": rho, "cond": cond, "zstar": zstar}

        return _memo((self.fp, key, "modal"), build)

    def _samples(self, z, key, K):
        """Samples k .. k + K of the piece from z, as columns (n, K + 1), or None (it grows).

        From memoised powers of the homogeneous map [[A, c], [0, 1]], grown by
        doubling as longer blocks are asked for: as accurate as stepping the
        map one sample at a time (the modal form z* + V diag(lam^j) w loses
        cond(V) ulps, which a switching loop can amplify). A piece with an
        eigenvalue outside the unit circle is left to the scalar path: its
        powers would amplify their own rounding.
        """
        mkey = (self.fp, key, "powers")
        P = _MEMO.get(mkey)
        if P is None:
            A, c = self._map(key)
            if max(abs(self._eig(key)[0])) > 1.0 + 1e-9:
                _MEMO[mkey] = P = False
            else:
                n = self.n
                M = np.eye(n + 1)
                M[:n, :n], M[:n, n] = A, c
                P = M[None]
        if P is False:
            return None
        if len(P) < K:
            while len(P) < K:
                P = np.concatenate([P, P @ P[-1]], axis=0)
            P = P[: self.k_max]
        _memo_put(mkey, P)
        zz = np.append(z, 1.0)
        return np.concatenate([z[:, None], (P[:K] @ zz)[:, :-1].T], axis=1)

    # -- the tail: a converging piece that can no longer change ---------

    _TAIL_GRID = 8  # points of each interval part where the intersample envelope is taken
    _TAIL_ALLOW = 2.0  # allowance on the intersample envelope for the points between them

    def _affine_rows(self, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(offset, row) of affine functionals given by their values on the columns 0, e_1..e_n."""
        vals = np.atleast_2d(vals)
        return vals[:, 0], vals[:, 1:] - vals[:, :1]

    def _tail_data(self, key):
        """The eigen-structure of the piece ``key`` and the functionals its tail must respect."""
        return _memo((self.fp, key, "tail"), lambda: self._build_tail(key))

    def _build_tail(self, key):
        q, side, contact, sat = key
        n, pl = self.n, self.plant
        kk, dd = (pl.kc / self.m, pl.bc / self.m) if contact else (0.0, 0.0)
        if sat != 0 or not contact or self.law_levels(q) is None:
            return None
        if (
            kk > 0.0
            and 0.25 * dd * dd < kk
            and math.sqrt(kk - 0.25 * dd * dd) * self.h > 0.25 * math.pi
        ):
            return None  # the intersample grid would be too coarse
        md = self._modal(key)
        if md is None or md["cond"] > 1e8 or md["rho"] >= 1.0 - 1e-9:
            return None  # growing, defective or nearly so: the modal bound would be loose
        lam, V, Vinv, zstar = md["lam"], md["V"], md["Vinv"], md["zstar"]
        E = np.vstack([np.zeros((1, n)), np.eye(n)]).T  # columns: 0, e_1, ..., e_n
        f, raw, fm, ulin, u = self._measure(E, q, contact, sat)
        var = {"x1": E[0], "x2": E[1], "f": fm}
        # sample functionals: the true force (the settling band, the minimum), the law's
        # variables (their levels), and the unsaturated command
        levels = self.law_levels(q)
        rows_s = [f, f] + [var[v] for v, _ in levels] + [ulin]
        # intersample functionals: f_c and x1 along every part, and the region's guards
        rows_i = []
        a1, a2 = E[0], E[1]
        guards = pl.model.guards(side, contact)
        grid = np.arange(1, self._TAIL_GRID + 1)[:, None] / self._TAIL_GRID
        for dur, lag in self._parts():
            ua = self._applied(E, u, lag) / self.m
            b1, b2 = affine_states(kk, dd, ua, a1, a2, dur * grid)  # (grid, n + 1)
            rows_i.append(pl.kc * b1 + pl.bc * b2)
            rows_i.append(b1)
            rows_i += [g.n1 * b1 + g.n2 * b2 + g.o for g in guards]
            a1, a2 = b1[-1], b2[-1]
        os_, Ms = self._affine_rows(np.array(rows_s))
        oi, Mi = self._affine_rows(np.concatenate(rows_i, axis=0))
        data = {
            "lam": lam, "rho": md["rho"], "V": V, "Vinv": Vinv, "zstar": zstar, "levels": levels, "n_g": len(guards),
            "Ms": Ms, "cs": os_ + Ms @ zstar, "absMVs": np.abs(Ms @ V),
            "Mi": Mi, "ci": oi + Mi @ zstar, "absMVi": np.abs(Mi @ V),
        }  # fmt: skip
        return data

    def tail(self, z, key, n_left, low, peak, pen, band):
        """The state n_left samples on, if nothing can happen until then.

        A piece whose affine map z -> A z + c converges (spectral radius < 1)
        and is diagonalisable, A = V diag(lambda) V^-1, has z_k - z* =
        V diag(lambda^k) w with w = V^-1 (z_0 - z*), so an affine functional
        l stays within b_j = sum_i |(l V)_i| |w_i| |lambda_i|^j of l(z*) at every
        sample k >= j (the bound only shrinks). If, with b_0, that envelope
        keeps the true force above the run's minimum and on one side of each edge of the settling band, every
        variable of the law on its side of each of the law's
        levels (:meth:`~hybridforce.core.laws.SwitchingLaw.decision_levels`), the
        command inside the actuator limit, and, at the points of a grid of
        every interval (with an allowance of 2x for the points between), f_c
        and x1 below the run's peaks and every guard of the region below
        zero, then no sample until the end can switch, saturate, cross the
        surface or change a metric, and the end state is
        z* + V diag(lambda^n) w.

        Returns
        -------
        (ndarray or None, int or None)
            The end state, or None and the number of samples after which the
            same test will pass (from max |lambda|^j), or None when it never will.
        """
        data = self._tail_data(key)
        if data is None:
            return None, None
        w = data["Vinv"] @ (z - data["zstar"])
        aw = np.abs(w)
        lo_band, hi_band = band
        cs, ci = data["cs"], data["ci"]
        # margins: how far each bound may reach (rows of the sample and intersample functionals)
        # the settling band: the force stays inside it, or stays out of it on one side (then
        # the last sample outside it is the final one, as stepping would find)
        c = cs[0]
        band_m = (
            min(c - lo_band, hi_band - c)
            if lo_band <= c <= hi_band
            else max(lo_band - c, c - hi_band)
        )
        ms = [band_m, c - low]
        for i, (_, level) in enumerate(data["levels"]):
            ms.append(abs(cs[2 + i] - level))
        ms.append(self.u_max - abs(cs[-1]))
        ds = data["absMVs"] @ aw
        g = self._TAIL_GRID
        lim = np.empty((2 + data["n_g"], 1))
        lim[0], lim[1], lim[2:] = peak, pen, 0.0
        ci3 = ci.reshape(-1, 2 + data["n_g"], g)
        mi = (lim[None] - ci3).ravel()
        di = self._TAIL_ALLOW * (data["absMVi"] @ aw)
        ms = np.array(ms)
        if ms.min() <= 0.0 or mi.min() <= 0.0:
            return None, None  # the fixed point itself is too close to a limit
        if (ds < ms).all() and (di < mi).all():
            zN = data["zstar"] + (data["V"] @ (data["lam"] ** n_left * w)).real
            return (zN if np.all(np.isfinite(zN)) else None), None
        # not yet: every bound shrinks at least as rho^j (rho = max |lambda|)
        with np.errstate(divide="ignore"):
            over = max(np.max(np.log(ds / ms)), np.max(np.log(di / mi)))
        rho = data["rho"]
        j = 1 if rho <= 0.0 else int(math.ceil(over / -math.log(rho))) + 1
        return None, j

    # -- one block ------------------------------------------------------

    def advance(self, z, q, side, contact, sat, k, n_left, calm_need, calm, settle):
        """Run up to K samples from z; return (J, Z, measured, metrics) or None."""
        K = min(self.K, n_left, self.k_max)
        if K < 4:
            return None
        key = self.key = (q, side, contact, sat)
        Z = self._samples(z, key, K)  # (n, K + 1): samples k..k+K
        if Z is None:
            return None
        K = Z.shape[1] - 1
        pre = Z[:, :K]
        f, raw, fm, ulin, u = self._measure(pre, q, contact, sat)
        bad = ~np.isfinite(Z[:, 1:]).all(axis=0)
        qn = self.sw.decide(np.full(K, q), pre[0], pre[1], fm)
        bad |= qn != q
        st = np.where(ulin > self.u_max, 1, np.where(ulin < -self.u_max, -1, 0))
        bad |= st != sat
        # region guards inside every interval part
        kk, dd = (self.plant.kc / self.m, self.plant.bc / self.m) if contact else (0.0, 0.0)
        if kk > 0.0 and 0.25 * dd * dd < kk and math.sqrt(kk - 0.25 * dd * dd) * self.h > math.pi:
            return None  # the piece turns more than half a period per sample: scalar path
        guards = self.plant.model.guards(side, contact)
        a1, a2 = pre[0], pre[1]
        ends = []
        for dur, lag in self._parts():
            ua = self._applied(pre, u, lag) / self.m
            b1, b2 = affine_states(kk, dd, ua, a1, a2, dur)
            acc0 = -kk * a1 - dd * a2 + ua
            acc1 = -kk * b1 - dd * b2 + ua
            for g in guards:
                g1 = g.n1 * b1 + g.n2 * b2 + g.o
                d0 = g.n1 * a2 + g.n2 * acc0
                d1 = g.n1 * b2 + g.n2 * acc1
                bad |= g1 >= 0.0
                # an interior maximum of g: does it reach the guard? (closed form, as the scalar path)
                for i in np.nonzero((d0 > 0.0) & (d1 < 0.0) & ~bad)[0]:
                    fl = Flow(kk, dd, float(ua[i]))
                    top = extremes(fl, float(a1[i]), float(a2[i]), g.n1, g.n2, g.o, dur)[1]
                    if top >= 0.0:
                        bad[i] = True
                        break
            ends.append((a1, a2, b1, b2, ua, dur, acc0, acc1))
            a1, a2 = b1, b2
        if settle is not None:
            s_force, s_band = settle
            ok = (q == 1) & contact & (np.abs(f - s_force) <= s_band)
            # run[j]: samples in a row with ok, ending at j (continuing the scalar path's count)
            idx = np.arange(K)
            last_bad = np.maximum.accumulate(np.where(ok, -1, idx))
            run = np.where(last_bad < 0, calm + idx + 1, idx - last_bad)
            bad |= run > calm_need
        J = int(np.argmax(bad)) if bad.any() else K
        calm_out = int(run[J - 1]) if settle is not None and J > 0 else 0
        self.cut = J < K
        if J == 0:
            self.K = 64
            return None
        # a whole block: try four times as many; a cut one: twice what it got (the cut is
        # exact whatever K was, and a short block costs about as much as a long one)
        self.K = min(self.k_max, 4 * self.K) if J == K else max(64, 2 * J)
        # metrics over the accepted samples and intervals
        pk = pen = -math.inf
        pl = self.plant
        for a1, a2, b1, b2, ua, dur, acc0, acc1 in ends:
            a1, a2, b1, b2 = a1[:J], a2[:J], b1[:J], b2[:J]
            ua, acc0, acc1 = ua[:J], acc0[:J], acc1[:J]
            for n1, n2, which in ((pl.kc, pl.bc, "f"), (1.0, 0.0, "x")):
                if (which == "f" and not contact) or (which == "x" and not side):
                    continue
                v = np.maximum(n1 * a1 + n2 * a2, n1 * b1 + n2 * b2)
                inner = np.nonzero((n1 * a2 + n2 * acc0 > 0.0) & (n1 * b2 + n2 * acc1 < 0.0))[0]
                best = float(v.max())
                for i in inner:
                    fl = Flow(kk, dd, float(ua[i]))
                    best = max(best, extremes(fl, float(a1[i]), float(a2[i]), n1, n2, 0.0, dur)[1])
                if which == "f":
                    pk = max(pk, best)
                else:
                    pen = max(pen, best)
        return J, Z[:, : J + 1], (f[:J], fm[:J], u[:J]), (pk, pen), calm_out


def block_state(x1, x2, sensor, sent, blk: Block) -> np.ndarray:
    """The augmented state z of :class:`Block` from the scalar path's state.

    Parameters
    ----------
    x1, x2 : float
        Position (mm) and velocity (mm/s).
    sensor : Sensor
        The force sensor's filter (:class:`hybridforce.simulation.robot_plant.Sensor`).
    sent : list of float
        The commands sent so far (N), oldest first; the last ``blk.L`` are still
        in the delay line.
    blk : Block
        The block (its filter kind, ``nf`` and ``L``).

    Returns
    -------
    ndarray, shape (blk.n,)
        z = (x1, x2, filter state, delayed commands): the low-pass output, or
        the moving average's last ``nf`` readings newest first (nothing for no
        filter), then the last ``L`` commands newest first.
    """
    z = [x1, x2]
    if blk.kind == "lowpass":
        z.append(sensor.y)
    elif blk.kind == "moving-average":
        buf = sensor.buf
        z += [buf[-1 - i] for i in range(blk.nf)]
    z += [sent[-1 - i] for i in range(blk.L)]
    return np.array(z, dtype=float)


def block_restore(z: np.ndarray, sensor, blk: Block) -> None:
    """Put the filter state of z back into the scalar path's sensor.

    The delay line is not restored here: the caller appends the block's
    commands to its own list.

    Parameters
    ----------
    z : ndarray, shape (blk.n,)
        An augmented state (:func:`block_state`'s layout).
    sensor : Sensor
        The sensor, changed in place: its low-pass output, or its moving
        average's buffer and running total.
    blk : Block
        The block (its filter kind and ``nf``).
    """
    if blk.kind == "lowpass":
        sensor.y = float(z[2])
    elif blk.kind == "moving-average":
        # oldest first; the oldest slot is dropped at the next reading, so any value does
        vals = [0.0] + [float(z[2 + i]) for i in reversed(range(blk.nf))]
        sensor.buf = deque(vals)
        sensor.total = math.fsum(vals)
