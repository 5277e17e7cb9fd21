"""``hforce export``'s code generators: an :class:`~hybridforce.studies.export_check.Exported` as text.

Three forms of one controller, each a template filled with the design's
numbers (``repr`` of each float, so every number is baked in to the bit):

* :func:`python_source`: one standard-library file, class ``HybridForceController``;
* :func:`c_source`: one header-only C99 file, no allocation;
* :func:`ros2_parameters`: ``hybrid_force_controller: ros__parameters:``.

and :func:`check_table`, ``--check``'s report as a table.

This module formats; it computes nothing (the numbers come from
:func:`~hybridforce.studies.export_check.exported_controller`).
"""

from __future__ import annotations

import math

from hybridforce import __version__
from hybridforce.output.terminal import FitTable, table
from hybridforce.simulation.mujoco_loop import calibrate, point_mass_mjcf
from hybridforce.studies.export_check import (
    DEFAULT_RATE,
    ExportCheck,
    Exported,
    exported_controller,
)
from hybridforce.synthesis.design import Design

__all__ = [
    "LAW_CODES",
    "FILTER_CODES",
    "c_source",
    "check_table",
    "exported_python",
    "mjcf_source",
    "python_source",
    "render",
    "ros2_parameters",
]

#: The laws the templates implement, with their code in the C export.
LAW_CODES = {"hybrid": 0, "disc": 1, "threshold": 2, "position-hysteresis": 3}
#: The filters, with their code in the C export.
FILTER_CODES = {"none": 0, "lowpass": 1, "moving-average": 2}

_UNITS = {
    "k_p": "N/mm",
    "k_d": "N s/mm",
    "k_f": "1 (dimensionless)",
    "k_v": "N s/mm",
    "x1_d": "mm",
    "f_c_d": "N",
    "gamma1": "N",
    "gamma2": "N",
    "phi1": "mm",
    "phi2": "mm",
    "u_max": "N (.inf: no limit)",
    "rate": "Hz: one step() per sample",
    "filter": "none | lowpass | moving-average",
    "coefficient": "1 (low-pass a at the rate: y = a x + (1 - a) y_prev)",
    "cutoff": "Hz (for the record: the coefficient is what runs)",
    "samples": "samples (moving-average length)",
    "law": "switching law: " + " | ".join(LAW_CODES),
    "units": "mm: step() takes mm, mm/s, N; si: m, m/s, N (converted inside)",
}


def _py(x: float) -> str:
    if math.isinf(x):
        return 'float("inf")' if x > 0 else 'float("-inf")'
    return repr(float(x))


def _c(x: float) -> str:
    if math.isinf(x):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    return repr(float(x))


def _yaml(x) -> str:
    if isinstance(x, str):
        return f'"{x}"'
    if isinstance(x, int):
        return str(x)
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    return repr(float(x))


def _values(e: Exported) -> dict:
    """Every parameter of the export, by name, in the ROS 2 file's order."""
    out = {"law": e.law, "units": e.units, "rate": float(e.rate)}
    for k in ("k_p", "k_d", "k_f", "k_v", "x1_d", "f_c_d", "gamma1", "gamma2"):
        out[k] = float(getattr(e, k))
    out.update({"phi1": 0.0, "phi2": 0.0})
    out.update({k: float(v) for k, v in e.law_params})
    out["filter"] = e.filter
    out["coefficient"] = float(e.coefficient)
    out["samples"] = int(e.samples)
    out["u_max"] = float(e.u_max)
    return out


def _not_given(e: Exported, comment: str) -> str:
    lines = [
        "Not given to the controller, and why: the delay "
        f"({e.delay:g} s in the design) and the force-sensor bias ({e.bias:g} N) belong to "
        "the robot, not the controller; the mass "
        f"({e.mass:g} N s^2/mm) too: it enters only through the gains.",
    ]
    return "\n".join(comment + s for s in lines)


def _header(e: Exported) -> list[str]:
    law_p = ", ".join(f"{k} = {v!r} mm" for k, v in e.law_params)
    filt = {
        "none": "none",
        "lowpass": f"low-pass, a = {e.coefficient!r}"
        + (f" (cutoff {e.cutoff:g} Hz at {e.rate:g} Hz)" if e.cutoff is not None else ""),
        "moving-average": f"moving average of {e.samples} samples",
    }[e.filter]
    units = (
        "inputs in m (x1), m/s (x2) and N (force), converted to mm inside; u in N"
        if e.units == "si"
        else "inputs in mm (x1), mm/s (x2) and N (force); u in N"
    )
    return [
        f"Hybrid position/force controller exported by hforce {e.version}.",
        "",
        f"Design: {e.source} (SHA-256 {e.sha256}).",
        f"Units: {units}. Rate: {e.rate:g} Hz (one step per sample).",
        f"Law: {e.law}" + (f" ({law_p})" if law_p else "") + f". Force filter: {filt}.",
        f"u saturated to +-u_max = {e.u_max:g} N.",
        "kappa_P (mode 0): u = -k_p (x1 - x1_d) - k_d x2;",
        "kappa_F (mode 1): u = f + k_f (f_c_d - f) - k_v x2, f the filtered force.",
        "Each step: filter the measured force, decide the mode on the measured",
        "values, compute u from the new mode's controller, saturate it.",
    ]


_PY = '''"""@DOC@
"""

import math

__all__ = ["HybridForceController"]

_LAWS = ("hybrid", "disc", "threshold", "position-hysteresis")
_FILTERS = ("none", "lowpass", "moving-average")


def _scalar(text):
    """One value of the YAML subset a ROS 2 parameters file uses."""
    s = text.strip()
    if len(s) >= 2 and s[0] == s[-1] and s[0] in "\\"'":
        return s[1:-1]
    low = s.lower()
    if low in (".inf", "+.inf", "inf"):
        return math.inf
    if low in ("-.inf", "-inf"):
        return -math.inf
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        return s


def _strip_comment(line):
    out, quote = [], None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\\"'":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1] in " \\t"):
            break
        out.append(ch)
    return "".join(out).rstrip()


def parse_parameters(text, node="hybrid_force_controller"):
    """The ``ros__parameters`` of ``node`` in a ROS 2 parameters file (a YAML subset).

    Nested block mappings of ``key: value`` lines, comments, quoted strings,
    numbers, booleans and .inf; no flow collections, anchors or multi-line values.
    """
    stack = [(-1, {})]
    for raw in text.splitlines():
        line = _strip_comment(raw)
        if not line.strip() or line.strip() == "---":
            continue
        indent = len(line) - len(line.lstrip(" "))
        key, sep, value = line.strip().partition(":")
        if not sep:
            raise ValueError("not a key: value line: %r" % raw)
        while indent <= stack[-1][0]:
            stack.pop()
        parent = stack[-1][1]
        key = key.strip().strip("\\"'")
        if value.strip():
            parent[key] = _scalar(value)
        else:
            parent[key] = {}
            stack.append((indent, parent[key]))
    root = stack[0][1]
    try:
        return dict(root[node]["ros__parameters"])
    except (KeyError, TypeError):
        raise ValueError("no %s: ros__parameters: in the file" % node) from None


class HybridForceController:
    """@CLASSDOC@

    Attributes
    ----------
    mode : int
        0: kappa_P (position control), 1: kappa_F (force control).
    """

    #: The design's numbers (the design's units: mm, s, N).
    PARAMETERS = {
@PARAMS@
    }

    def __init__(self, **parameters):
        p = dict(self.PARAMETERS)
        unknown = set(parameters) - set(p)
        if unknown:
            raise ValueError("unknown parameters: %s" % ", ".join(sorted(unknown)))
        p.update(parameters)
        if p["law"] not in _LAWS:
            raise ValueError("unknown law %r" % (p["law"],))
        if p["filter"] not in _FILTERS:
            raise ValueError("unknown filter %r" % (p["filter"],))
        if p["units"] not in ("mm", "si"):
            raise ValueError("unknown units %r" % (p["units"],))
        self.parameters = p
        self.law = p["law"]
        self.rate = float(p["rate"])
        self.k_p, self.k_d = float(p["k_p"]), float(p["k_d"])
        self.k_f, self.k_v = float(p["k_f"]), float(p["k_v"])
        self.x1_d, self.f_c_d = float(p["x1_d"]), float(p["f_c_d"])
        self.gamma1, self.gamma2 = float(p["gamma1"]), float(p["gamma2"])
        self.phi1, self.phi2 = float(p["phi1"]), float(p["phi2"])
        self.filter = p["filter"]
        self.coefficient = float(p["coefficient"])
        self.samples = int(p["samples"])
        self.u_max = float(p["u_max"])
        self.si = p["units"] == "si"
        self.reset()

    @classmethod
    def from_parameters(cls, path, node="hybrid_force_controller"):
        """A controller with the numbers of a ROS 2 parameters file (``hforce export --lang ros2``).

        Parameters
        ----------
        path : str or path-like
            The parameters file.
        node : str
            The node's name in it.

        Returns
        -------
        HybridForceController
        """
        with open(path, encoding="utf-8") as f:
            params = parse_parameters(f.read(), node)
        return cls(**{k: v for k, v in params.items() if k in cls.PARAMETERS})

    def reset(self, q0=0):
        """Start again in mode ``q0``, the filter unset (it settles on the next reading).

        Parameters
        ----------
        q0 : int
            The mode: 0 kappa_P, 1 kappa_F.
        """
        self.mode = int(q0)
        self._y = None
        self._buf = []
        self._head = 0
        self._total = 0.0
        self._count = 0

    def _filter(self, x):
        if self.filter == "none":
            return x
        if self.filter == "lowpass":
            self._y = x if self._y is None else self._y + self.coefficient * (x - self._y)
            return self._y
        n = self.samples
        if not self._buf:
            self._buf = [x] * n
            self._head = 0
            self._total = x * n
            return x
        old = self._buf[self._head]
        self._buf[self._head] = x
        self._head = (self._head + 1) % n
        self._count += 1
        if self._count % 1024 == 0:  # re-sum now and then: no drift over long runs
            self._total = math.fsum(self._buf)
        else:
            self._total += x - old
        return self._total / n

    def step(self, f_measured, x1, x2):
        """One sample: filter the force, decide the mode, compute u and saturate it.

        Parameters
        ----------
        f_measured : float
            The force sensor's reading (N), before the filter.
        x1 : float
            Position (mm; m with units si), 0 at the surface, positive into it.
        x2 : float
            Velocity (mm/s; m/s with units si).

        Returns
        -------
        float
            The command u (N), within [-u_max, u_max].
        """
        if self.si:
            x1 = x1 * 1000.0
            x2 = x2 * 1000.0
        f = self._filter(f_measured)
        q = self.mode
        law = self.law
        if law == "hybrid":
            if q == 0 and f >= self.gamma2:
                q = 1
            elif q == 1 and f <= self.gamma1:
                q = 0
        elif law == "disc":
            q = 1 if x1 >= 0.0 else 0
        elif law == "threshold":
            q = 1 if f >= self.gamma2 else 0
        else:  # position-hysteresis
            if q == 0 and abs(x1) <= self.phi1:
                q = 1
            elif q == 1 and abs(x1) >= self.phi2:
                q = 0
        self.mode = q
        if q == 0:
            u = -self.k_p * (x1 - self.x1_d) - self.k_d * x2
        else:
            u = f + self.k_f * (self.f_c_d - f)
            if self.k_v:
                u = u - self.k_v * x2
        if u > self.u_max:
            u = self.u_max
        elif u < -self.u_max:
            u = -self.u_max
        return u
'''


def python_source(e: Exported) -> str:
    """The Python export: one standard-library file, class ``HybridForceController``.

    Parameters
    ----------
    e : Exported
        The controller's numbers.

    Returns
    -------
    str
    """
    doc = "\n".join(_header(e)) + "\n\n" + _not_given(e, "")
    doc += (
        "\n\nUse: c = HybridForceController(); c.reset(q0=0); then at each sample "
        "u = c.step(f_measured, x1, x2).\nHybridForceController.from_parameters(path) "
        "loads a ROS 2 parameters file (hforce export --lang ros2)."
    )
    width = max(len(k) for k in _values(e)) + 3
    params = "\n".join(
        f"        {repr(k) + ':':<{width}} {_py(v) if isinstance(v, float) else repr(v)},"
        f"  # {_UNITS.get(k, '')}"
        for k, v in _values(e).items()
    )
    cls_doc = f"The design's controller at {e.rate:g} Hz, law {e.law}: one ``step`` per sample."
    return _PY.replace("@DOC@", doc).replace("@CLASSDOC@", cls_doc).replace("@PARAMS@", params)


_C = """/* @DOC@
 *
 * C99, header-only, no allocation, no locks, no I/O: safe in a real-time loop.
 * Build with floating-point contraction off (-ffp-contract=off) to get the
 * same u as hforce to the bit.
 *
 * Use: hforce_controller c; hforce_controller_init(&c);
 *      at each sample: u = hforce_controller_step(&c, f_measured, x1, x2);
 */
#ifndef HFORCE_CONTROLLER_H
#define HFORCE_CONTROLLER_H

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HFORCE_LAW @LAW@        /* @LAWNAME@ (0 hybrid, 1 disc, 2 threshold, 3 position-hysteresis) */
#define HFORCE_FILTER @FILTER@     /* @FILTERNAME@ (0 none, 1 lowpass, 2 moving-average) */
#define HFORCE_MA_SAMPLES @SAMPLES@ /* moving-average ring buffer length (fixed) */
#define HFORCE_UNITS_SI @SI@    /* 1: inputs in m, m/s (converted to mm inside) */
#define HFORCE_RATE @RATE@   /* Hz: one step per sample */
#define HFORCE_FSUM_PARTIALS 64

typedef struct hforce_controller {
    double k_p;          /* N/mm */
    double k_d;          /* N s/mm */
    double k_f;          /* 1 */
    double k_v;          /* N s/mm */
    double x1_d;         /* mm */
    double f_c_d;        /* N */
    double gamma1;       /* N */
    double gamma2;       /* N */
    double phi1;         /* mm */
    double phi2;         /* mm */
    double coefficient;  /* low-pass a */
    double u_max;        /* N */
    int mode;            /* 0 kappa_P, 1 kappa_F */
    int settled;         /* the filter has a reading */
    double y;            /* low-pass state */
    double buf[HFORCE_MA_SAMPLES];
    int head;
    double total;
    long count;
} hforce_controller;

/* Correctly rounded sum (Shewchuk's algorithm as Python's math.fsum), fixed storage. */
static inline double hforce_fsum_(const double *v, int n) {
    double p[HFORCE_FSUM_PARTIALS];
    int np = 0, i, j;
    double x, y, t, hi = 0.0, lo = 0.0, yr, plain = 0.0;
    for (i = 0; i < n; i++) plain += v[i];
    if (!isfinite(plain)) return plain;
    for (i = 0; i < n; i++) {
        int k = 0;
        x = v[i];
        for (j = 0; j < np; j++) {
            y = p[j];
            if (fabs(x) < fabs(y)) { t = x; x = y; y = t; }
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0) p[k++] = lo;
            x = hi;
        }
        np = k;
        if (x != 0.0) {
            if (np >= HFORCE_FSUM_PARTIALS) return plain;
            p[np++] = x;
        }
    }
    hi = 0.0;
    if (np > 0) {
        hi = p[--np];
        while (np > 0) {
            x = hi;
            y = p[--np];
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0) break;
        }
        if (np > 0 && ((lo < 0.0 && p[np - 1] < 0.0) || (lo > 0.0 && p[np - 1] > 0.0))) {
            y = lo * 2.0;
            x = hi + y;
            yr = x - hi;
            if (y == yr) hi = x;
        }
    }
    return hi;
}

static inline void hforce_controller_reset(hforce_controller *c, int q0) {
    c->mode = q0;
    c->settled = 0;
    c->y = 0.0;
    c->head = 0;
    c->total = 0.0;
    c->count = 0;
}

static inline void hforce_controller_init(hforce_controller *c) {
@INIT@
    hforce_controller_reset(c, 0);
}

static inline int hforce_controller_mode(const hforce_controller *c) { return c->mode; }

static inline double hforce_filter_(hforce_controller *c, double x) {
#if HFORCE_FILTER == 1
    if (!c->settled) { c->settled = 1; c->y = x; } else { c->y = c->y + c->coefficient * (x - c->y); }
    return c->y;
#elif HFORCE_FILTER == 2
    int i;
    double old;
    if (!c->settled) {
        c->settled = 1;
        for (i = 0; i < HFORCE_MA_SAMPLES; i++) c->buf[i] = x;
        c->head = 0;
        c->total = x * (double)HFORCE_MA_SAMPLES;
        return x;
    }
    old = c->buf[c->head];
    c->buf[c->head] = x;
    c->head = (c->head + 1) % HFORCE_MA_SAMPLES;
    c->count += 1;
    if (c->count % 1024 == 0) c->total = hforce_fsum_(c->buf, HFORCE_MA_SAMPLES);
    else c->total += x - old;
    return c->total / (double)HFORCE_MA_SAMPLES;
#else
    (void)c;
    return x;
#endif
}

/* One sample: filter the force, decide the mode, compute u, saturate it to +-u_max. */
static inline double hforce_controller_step(hforce_controller *c, double f_measured, double x1,
                                            double x2) {
    double f, u;
    int q = c->mode;
#if HFORCE_UNITS_SI
    x1 = x1 * 1000.0;
    x2 = x2 * 1000.0;
#endif
    f = hforce_filter_(c, f_measured);
#if HFORCE_LAW == 0
    if (q == 0 && f >= c->gamma2) q = 1;
    else if (q == 1 && f <= c->gamma1) q = 0;
#elif HFORCE_LAW == 1
    q = x1 >= 0.0 ? 1 : 0;
#elif HFORCE_LAW == 2
    q = f >= c->gamma2 ? 1 : 0;
#else
    if (q == 0 && fabs(x1) <= c->phi1) q = 1;
    else if (q == 1 && fabs(x1) >= c->phi2) q = 0;
#endif
    c->mode = q;
    if (q == 0) {
        u = -c->k_p * (x1 - c->x1_d) - c->k_d * x2;
    } else {
        u = f + c->k_f * (c->f_c_d - f);
        if (c->k_v != 0.0) u = u - c->k_v * x2;
    }
    if (u > c->u_max) u = c->u_max;
    else if (u < -c->u_max) u = -c->u_max;
    return u;
}

#ifdef __cplusplus
}
#endif

#endif /* HFORCE_CONTROLLER_H */
"""


def c_source(e: Exported) -> str:
    """The C export: one header-only C99 file (static inline functions, no allocation).

    Parameters
    ----------
    e : Exported
        The controller's numbers.

    Returns
    -------
    str
    """
    doc = "\n".join(_header(e)) + "\n\n" + _not_given(e, "")
    doc = doc.replace("\n", "\n * ").replace(" * \n", " *\n").replace("*/", "* /")
    v = _values(e)
    init = "\n".join(
        f"    c->{k} = {_c(v[k])};"
        for k in (
            "k_p", "k_d", "k_f", "k_v", "x1_d", "f_c_d", "gamma1", "gamma2", "phi1", "phi2",
            "coefficient", "u_max",
        )
    )  # fmt: skip
    subs = {
        "@DOC@": doc,
        "@LAWNAME@": e.law,
        "@LAW@": str(LAW_CODES[e.law]),
        "@FILTERNAME@": e.filter,
        "@FILTER@": str(FILTER_CODES[e.filter]),
        "@SAMPLES@": str(max(1, int(e.samples))),
        "@SI@": "1" if e.units == "si" else "0",
        "@RATE@": _c(e.rate),
        "@INIT@": init,
    }
    out = _C
    for k, s in subs.items():
        out = out.replace(k, s)
    return out


def ros2_parameters(e: Exported) -> str:
    """The ROS 2 parameters file: ``hybrid_force_controller: ros__parameters:``, units in comments.

    Parameters
    ----------
    e : Exported
        The controller's numbers.

    Returns
    -------
    str
    """
    head = "\n".join("# " + s if s else "#" for s in _header(e))
    head += "\n" + _not_given(e, "# ")
    v = _values(e)
    if e.cutoff is not None:
        v = {**v, "cutoff": float(e.cutoff)}
    width = max(len(k) for k in v) + 1
    body = "\n".join(
        f"    {k + ':':<{width}} {_yaml(x)}  # {_UNITS.get(k, '')}" for k, x in v.items()
    )
    return f"{head}\nhybrid_force_controller:\n  ros__parameters:\n{body}\n"


def render(e: Exported, lang: str) -> str:
    """The export in language ``lang`` (``python``, ``c`` or ``ros2``).

    Parameters
    ----------
    e : Exported
        The controller's numbers.
    lang : str
        The language.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        For an unknown language or a law the templates do not implement.
    """
    if e.law not in LAW_CODES:
        raise ValueError(f"the export does not implement the law {e.law!r}")
    forms = {"python": python_source, "c": c_source, "ros2": ros2_parameters}
    if lang not in forms:
        raise ValueError(f"unknown language {lang!r}; expected one of {list(forms)}")
    return forms[lang](e)


_LOADED: dict[str, type] = {}


def exported_python(d: Design, law: str = "hybrid", rate: float | None = None):
    """A fresh instance of the Python export of design ``d``: what ``hforce export --lang python`` writes.

    The source :func:`python_source` renders is compiled and its
    ``HybridForceController`` instantiated (one compile per distinct source),
    so the MuJoCo method runs the very file a user deploys.

    Parameters
    ----------
    d : Design
        The design.
    law : str
        The switching law.
    rate : float, optional
        The controller's rate (Hz); default the design's.

    Returns
    -------
    HybridForceController
        ``reset(q0)``, ``step(f_measured, x1, x2) -> u``, ``mode``.
    """
    source = python_source(exported_controller(d, law, "mm", rate=rate))
    cls = _LOADED.get(source)
    if cls is None:
        ns: dict = {"__name__": "hforce_controller"}
        exec(compile(source, "hforce_controller.py", "exec"), ns)
        cls = _LOADED[source] = ns["HybridForceController"]
    return cls()


def mjcf_source(d: Design, rate: float | None = None) -> str:
    """The MJCF export: the 1-DOF loop in MuJoCo, its contact calibrated to the design's surface.

    Parameters
    ----------
    d : Design
        The design (its surface, its robot's mass and rate).
    rate : float, optional
        The control rate (Hz) the time step is chosen for; default the design's, else 1000.

    Returns
    -------
    str
    """
    rate = float(rate if rate is not None else (d.robot.rate or DEFAULT_RATE))
    cal = calibrate(d.robot.mass, d.k_c, d.b_c, rate)
    head = (
        f"<!-- hforce {__version__} export --lang mjcf of {d.source}.\n"
        "     Run the exported controller (hforce export --lang python) at the rate on it,\n"
        "     giving it this model's contact force (efc_force of the tip's contact) as the\n"
        "     measured force; or give your scene's surface and tool geoms the class\n"
        "     hforce_surface and recalibrate solref for your scene: MuJoCo scales it by its\n"
        "     efc_diagA, the contact's inverse mass as MuJoCo estimates it (docs/mujoco.md). -->\n"
    )
    return head + point_mass_mjcf(cal)


def check_table(res: ExportCheck, plain: bool = False) -> FitTable:
    """``hforce export --check``'s runs as a table: samples, switches, difference, verdict.

    Parameters
    ----------
    res : ExportCheck
        The check (:func:`~hybridforce.studies.export_check.check_export`), not skipped.
    plain : bool
        Plain ASCII (not a terminal).

    Returns
    -------
    FitTable
        Titled with the language and the method; one row per run (its name, the
        samples replayed, the switches, the largest relative difference of u, ok
        or DIFFERS).
    """
    rows = [
        (r.name, str(r.samples), str(r.switches), f"{r.max_rel_diff:.3g}", "ok" if r.ok else "DIFFERS")
        for r in res.runs
    ]  # fmt: skip
    cols = ["run", "samples", "switches", "max rel diff", "result"]
    return table(f"export --check ({res.lang}): {res.method}", cols, rows, plain)
