"""The nearest design that passes verify: what ``hforce verify --suggest`` computes.

For a design that fails, :func:`suggest` looks for the smallest relative
change to the controller keys the file gave that makes every check of
:func:`~hybridforce.studies.verify.verify` pass. The cost of a suggestion is
the sum, over the keys the file gave, of ``|now - was| / |was|`` (a key given
as 0 counts 1 when it changes; ``P_f``, ``rho`` and ``margin`` are measured by
rho = p2/p1). The method, deterministic throughout:

1. **Release.** A key left out of a file is synthesised (Section V). The keys
   the file gave are released, alone and in groups of up to three (and all of
   a tier at once), tier by tier in the order of :data:`TIERS`: the thresholds
   and x1_d first, then P_f and k_v, then the gains k_f, k_p, k_d (k_p and k_d
   left out take their defaults). A later tier is tried only when no release
   within the earlier ones passes, so the gains the file fixed stay as they are
   whenever a change of thresholds can repair the design. A release whose
   :func:`~hybridforce.synthesis.design.design` passes every check is a
   candidate; only the minimal ones (no released subset passes) are kept.
2. **Bisect.** For each candidate, every released key moves together along the
   segment from its given value to its synthesised one (log-scale for the
   positive gains k_p, k_d, k_f and for rho, linear otherwise), and the
   smallest fraction that passes is found by bisection; then each key in turn,
   gains first, is pulled back towards its given value as far as the others
   allow. Each value is then rounded to three significant digits, to the
   nearest or else away from the given value, when the design still passes.
3. **Pick and confirm.** The candidate of smallest cost is run through
   :func:`~hybridforce.studies.verify.verify` (simulation evidence included);
   one that fails it is moved further towards its synthesised end, and failing
   that the next candidate is tried. A suggestion always passes verify unless
   no release of the given keys does, when the fully synthesised design is
   returned with ``ok`` false.

Each change says which of the input's failing checks it repairs: the checks
that fail when that one change alone is undone (or, if none do, those it
repairs on its own). Keys the file did not give can change too (a new k_f
gives a new synthesised P_f): they are listed, marked as not given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

from hybridforce.config.load import config_from_mapping, config_to_mapping
from hybridforce.config.model import Config
from hybridforce.config.schema import LAW_KEYS
from hybridforce.errors import ConfigError
from hybridforce.studies.verify import VerifyReport, verify
from hybridforce.synthesis.design import Design, design

__all__ = ["TIERS", "Change", "Suggestion", "controller_mapping", "suggest"]

#: The tunable keys, in order of preference: a later tier is changed only when the earlier cannot help.
TIERS: tuple[tuple[str, ...], ...] = (
    ("gamma1", "gamma2", "x1_d", *sorted(LAW_KEYS)),
    ("P_f", "k_v"),
    ("k_f", "k_p", "k_d"),
)
#: The config keys behind a tunable key (P_f is given as P_f, rho or margin; searched by rho).
_CONFIG_KEYS = {"P_f": ("P_f", "rho", "margin")}
#: Keys interpolated on a log scale (positive by the schema).
_LOG = frozenset({"k_p", "k_d", "k_f", "P_f"})
_GROUP = 3  # largest group released together (besides a whole tier)
_BISECT = 24  # bisection steps (fraction resolution 6e-8)
_DIGITS = 3  # significant digits of a rounded suggestion
_BACK_OFF = (
    0.1,
    0.25,
    0.5,
    1.0,
)  # fractions of the way to the synthesised end tried when verify fails


@dataclass(frozen=True)
class Change:
    """One controller key of the suggestion that differs from the input's design.

    Attributes
    ----------
    key : str
        The controller key (``P_f`` as a matrix).
    was, now : float or list
        The input design's value and the suggestion's.
    given : bool
        Whether the file gave the key (else it was synthesised, and follows the others).
    repairs : tuple of str
        The names of the input's failing checks this change repairs.
    relative : float or None
        ``|now - was| / |was|`` for a given key (rho = p2/p1 for P_f); None for the others.
    note : str
        For P_f, rho before and after.
    """

    key: str
    was: object
    now: object
    given: bool
    repairs: tuple[str, ...] = ()
    relative: float | None = None
    note: str = ""

    def to_dict(self) -> dict:
        """The JSON form: ``{key, was, now, given, relative, repairs}``."""
        return {
            "key": self.key,
            "was": self.was,
            "now": self.now,
            "given": self.given,
            "relative": self.relative,
            "repairs": list(self.repairs),
        }


@dataclass(frozen=True, eq=False)
class Suggestion:
    """The nearest design found that passes verify, and how it differs from the input.

    Attributes
    ----------
    report : VerifyReport
        Verify's report on the suggested design (``report.design`` is the design).
    changes : tuple of Change
        Every controller key that differs from the input's design.
    released : tuple of str
        The given keys the search released (the candidate that won).
    relative_change : float
        Sum over the given keys of ``|now - was| / |was|`` (rho for P_f).
    failed : tuple of str
        The names of the checks the input failed.
    """

    report: VerifyReport
    changes: tuple[Change, ...]
    released: tuple[str, ...]
    relative_change: float
    failed: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Whether the suggested design passes verify."""
        return self.report.ok

    @property
    def design(self) -> Design:
        """The suggested design."""
        return self.report.design

    def controller(self) -> dict:
        """The suggested controller, every key explicit (:func:`controller_mapping`)."""
        return controller_mapping(self.design)

    def to_config_mapping(self) -> dict:
        """The suggested design in the input format, as ``hforce design -o`` writes it."""
        out = self.design.to_config_mapping()
        out["controller"] = self.controller()
        return out

    def to_dict(self) -> dict:
        """The JSON form, verify's ``suggestion`` (docs/json.md)."""
        return {
            "controller": self.controller(),
            "changes": [c.to_dict() for c in self.changes],
            "released": list(self.released),
            "relative_change": self.relative_change,
            "failed": list(self.failed),
            "checks": [c.to_dict() for c in self.report.checks if not c.passed],
            "ok": self.ok,
        }


def controller_mapping(d: Design) -> dict:
    """A design's controller as a file gives it: every key explicit, k_v, P_f and law keys included.

    Parameters
    ----------
    d : Design
        The design.

    Returns
    -------
    dict
        ``{k_p, k_d, k_f, x1_d, gamma1, gamma2, k_v, P_f, <law keys>}``.
    """
    out = {**d.controller_dict(), "k_v": float(d.k_v), "P_f": d.P_f.tolist()}
    out.update({k: float(v) for k, v in d.law_params})
    return out


def suggest(
    cfg: Config,
    report: VerifyReport | None = None,
    *,
    impacts: int = 201,
    starts: int = 101,
    t_max: float = 20.0,
    tol: float = 1e-3,
    law: str = "hybrid",
    executor=None,
) -> Suggestion | None:
    """The nearest design that passes verify, for a design that fails it.

    Parameters
    ----------
    cfg : Config
        The configuration verified (one surface, not a box).
    report : VerifyReport, optional
        Verify's report on ``cfg``, when already computed (else it is run).
    impacts : int
        As in :func:`~hybridforce.studies.verify.verify`, for the confirmation.
    starts : int
        As in :func:`~hybridforce.studies.verify.verify`.
    t_max : float
        As in :func:`~hybridforce.studies.verify.verify` (s).
    tol : float
        As in :func:`~hybridforce.studies.verify.verify`.
    law : str
        The switching law verified.
    executor : Executor, optional
        Where verify's evidence runs go.

    Returns
    -------
    Suggestion or None
        None when ``cfg`` already passes verify; else the suggestion, whose
        ``ok`` is false only when no release of the given keys passes.
    """
    kw = dict(impacts=impacts, starts=starts, t_max=t_max, tol=tol, law=law, executor=executor)
    if report is None:
        report = verify(cfg, **kw)
    if report.ok:
        return None
    search = _Search(cfg, report, kw)
    return search.run()


class _Search:
    """The state of one search: the input, its given keys and values, verify's options."""

    def __init__(self, cfg: Config, report: VerifyReport, kw: dict):
        self.cfg, self.report, self.kw = cfg, report, kw
        self.base = config_to_mapping(cfg, only_given=True)
        self.d0 = report.design
        ctl = self.base.get("controller", {})
        order = [k for tier in TIERS for k in tier]
        self.given = [k for k in order if any(c in ctl for c in _CONFIG_KEYS.get(k, (k,)))]
        self.was = {k: _value(self.d0, k) for k in self.given}
        self.failed = tuple(c.name for c in report.checks if not c.passed)

    # -- configurations ----------------------------------------------------

    def config(self, point: dict, released: tuple[str, ...] = ()) -> Config | None:
        """The input with ``point``'s keys set and ``released``'s left out; None if it does not load."""
        data = {s: dict(body) for s, body in self.base.items()}
        ctl = data.setdefault("controller", {})
        for k in (*point, *released):
            for c in _CONFIG_KEYS.get(k, (k,)):
                ctl.pop(c, None)
        for k, v in point.items():
            ctl["rho" if k == "P_f" else k] = v
        try:
            return config_from_mapping(data, source=self.cfg.source)
        except ConfigError:  # a point outside the schema's ranges is not a design
            return None

    def passes(self, point: dict, released: tuple[str, ...] = ()) -> Design | None:
        """The design of a point when it passes every design check, else None."""
        cfg = self.config(point, released)
        if cfg is None:
            return None
        d = design(cfg)
        return d if d.ok else None

    def cost(self, point: dict) -> float:
        """Sum of the relative changes of the given keys."""
        return sum(_relative(self.was[k], v) for k, v in point.items())

    # -- the search ----------------------------------------------------------

    def run(self) -> Suggestion:
        for level in range(1, len(TIERS) + 1):
            allowed = [k for k in self.given if any(k in t for t in TIERS[:level])]
            new = {k for k in allowed if k in TIERS[level - 1]}
            if not new:
                continue
            found = self.candidates(allowed, new)
            ranked = sorted(found, key=lambda c: (c[0], c[1]))
            for _, _, released, point, end in ranked:
                rep = self.confirm(point, end)
                if rep is not None:
                    return self.suggestion(rep, released)
        released = tuple(self.given)
        cfg = self.config({}, released) or self.cfg
        return self.suggestion(verify(cfg, **self.kw), released)

    def candidates(self, allowed: list[str], new: set[str]) -> list[tuple]:
        """The minimal passing releases within ``allowed``, each bisected: (cost, index, released, point, end)."""
        groups = [
            g for n in range(1, min(_GROUP, len(allowed)) + 1) for g in combinations(allowed, n)
        ]
        if len(allowed) > _GROUP:
            groups.append(tuple(allowed))
        out, passing = [], []
        for i, g in enumerate(groups):
            if not new & set(g) or any(set(p) <= set(g) for p in passing):
                continue
            d = self.passes({}, g)
            if d is None:
                continue
            passing.append(g)
            end = {k: _value(d, k) for k in g}
            point = self.nearest(end)
            out.append((self.cost(point), i, g, point, end))
        return out

    def nearest(self, end: dict) -> dict:
        """The point nearest the given values on the way to ``end`` that passes (steps 2 and 3)."""
        keys = list(end)
        along = {k: 1.0 for k in keys}

        def point(fr: dict) -> dict:
            return {k: _along(self.was[k], end[k], fr[k], k in _LOG) for k in keys}

        if self.passes(point(along)) is None:
            return dict(end)  # the explicit end does not pass: keep the release as synthesised
        lo, hi = 0.0, 1.0
        for _ in range(_BISECT):
            mid = 0.5 * (lo + hi)
            if self.passes(point(dict.fromkeys(keys, mid))) is not None:
                hi = mid
            else:
                lo = mid
        along = dict.fromkeys(keys, hi)
        for k in reversed(keys):  # gains last in the order: pulled back first
            lo, hi = 0.0, along[k]
            for _ in range(_BISECT):
                mid = 0.5 * (lo + hi)
                if self.passes(point({**along, k: mid})) is not None:
                    hi = mid
                else:
                    lo = mid
            along[k] = hi
        best = {k: v for k, v in point(along).items() if along[k] > 0.0}
        for k in list(best):  # a rounder number when it still passes: nearest, else away
            for r in (_round(self.was[k], best[k], False), _round(self.was[k], best[k], True)):
                if self.passes({**best, k: r}) is not None:
                    best[k] = r
                    break
        return best

    def confirm(self, point: dict, end: dict) -> VerifyReport | None:
        """Verify the point; when it fails, points further towards ``end``; None if none passes."""
        tried = [point]
        for f in _BACK_OFF:
            tried.append({k: _along(point.get(k, self.was[k]), end[k], f, k in _LOG) for k in end})
        for p in tried:
            cfg = self.config(p)
            if cfg is None:
                continue
            rep = verify(cfg, **self.kw)
            if rep.ok:
                return rep
        return None

    # -- the report ----------------------------------------------------------

    def suggestion(self, rep: VerifyReport, released: tuple[str, ...]) -> Suggestion:
        was, now = controller_mapping(self.d0), controller_mapping(rep.design)
        given_now = {k: _value(rep.design, k) for k in self.given}
        changed = [k for k in now if k not in was or was[k] != now[k]]
        changed += [k for k in was if k not in now]
        tuned = {k: v for k, v in given_now.items() if v != self.was[k]}
        changes = []
        for k in changed:
            given = k in self.given or (k == "P_f" and "P_f" in self.given)
            repairs = self.repairs(k, tuned) if given else ()
            rel = _relative(self.was[k], given_now[k]) if given else None
            note = ""
            if k == "P_f":
                note = f"rho = p2/p1: {self.d0.rho:.6g} -> {rep.design.rho:.6g}"
            changes.append(Change(k, was.get(k), now.get(k), given, repairs, rel, note))
        cost = sum(_relative(self.was[k], v) for k, v in given_now.items())
        return Suggestion(rep, tuple(changes), released, cost, self.failed)

    def repairs(self, key: str, tuned: dict) -> tuple[str, ...]:
        """The input's failing checks that fail again when ``key``'s change alone is undone."""
        if key not in tuned:
            return ()
        without = {k: v for k, v in tuned.items() if k != key}
        without[key] = self.was[key]
        back = self._failing(without)
        hit = tuple(n for n in self.failed if n in back)
        if hit:
            return hit
        alone = self._failing({key: tuned[key]})
        return tuple(n for n in self.failed if n not in alone)

    def _failing(self, point: dict) -> set[str]:
        cfg = self.config(point)
        if cfg is None:
            return set(self.failed)
        d = design(cfg)
        if d.ok:
            return {c.name for c in verify(cfg, **self.kw).checks if not c.passed}
        return {c.name for c in d.checks if not c.passed}


def _value(d: Design, key: str) -> float:
    """A tunable key's value in a design (rho for P_f)."""
    if key == "P_f":
        return float(d.rho)
    if key in LAW_KEYS:
        return float(dict(d.law_params).get(key, math.nan))
    return float(getattr(d, key))


def _along(was: float, now: float, t: float, log: bool) -> float:
    """The point at fraction ``t`` from ``was`` to ``now`` (log-scale if ``log`` and both positive)."""
    if t >= 1.0 or was == now:
        return now
    if t <= 0.0:
        return was
    if not (math.isfinite(was) and math.isfinite(now)):
        return now
    if log and was > 0 and now > 0:
        return was * (now / was) ** t
    return was + t * (now - was)


def _relative(was: float, now: float) -> float:
    """|now - was| / |was|; 1 for a change from 0 or from a non-finite value."""
    if was == now:
        return 0.0
    if not math.isfinite(was) or was == 0.0:
        return 1.0
    return abs(now - was) / abs(was)


def _round(was: float, v: float, away: bool) -> float:
    """``v`` to three significant digits: to the nearest, or away from ``was`` if ``away``."""
    if v == 0.0 or not math.isfinite(v) or v == was:
        return v
    scale = 10.0 ** (math.floor(math.log10(abs(v))) - _DIGITS + 1)
    q = v / scale
    if not away:
        r = round(q)
    else:
        r = math.floor(q) if v < was else math.ceil(q)
    return float(f"{r * scale:.{_DIGITS + 2}g}")
