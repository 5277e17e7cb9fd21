"""The arm against the 1-DOF prediction: the certified starts and impacts, side by side.

Only draws: every number comes from :func:`hybridforce.studies.arm_check.arm_rows`.
"""

from __future__ import annotations

from matplotlib.figure import Figure

from hybridforce.output.plots.layout import save_figure

__all__ = ["plot_arm_rows"]

_MARK = {
    "shipped": ("tab:blue", "o"),
    "no joint damping": ("tab:orange", "s"),
    "friction 0.5": ("tab:green", "^"),
    "PD on held inertia": ("tab:purple", "D"),
    "PD on held inertia, no joint damping": ("tab:red", "x"),
}


def plot_arm_rows(rows, path=None, title: str = "") -> Figure:
    """The certified starts (top row) and impacts (bottom row): arm against 1-DOF.

    Columns: impact velocity (starts only), peak force, settling time, and
    Lambda_n's range over each arm run (a bar) with its value at contact (a
    marker). The x axis is the start's distance d (mm) or impact velocity v
    (mm/s). The 1-DOF loop's prediction is the black line (the design's mass)
    and the grey dashed line (the mass with the tangential position and the
    angle held); each variant of the arm is one marker. A run whose force did
    not settle is drawn at the top of its panel as a downward triangle; a
    bounce as a large red ring.

    Parameters
    ----------
    rows : list of ArmRow
        :func:`hybridforce.studies.arm_check.arm_rows`' rows.
    path : str or os.PathLike, optional
        Where to write the figure, atomically.
    title : str
        The figure's title.

    Returns
    -------
    Figure
    """
    fig = Figure(figsize=(14.0, 7.0))
    axes = fig.subplots(2, 4)
    variants = list(dict.fromkeys(r.variant for r in rows))
    metrics = (
        ("impact velocity (mm/s)", lambda s: s.impact_velocity),
        ("peak force (N)", lambda s: s.peak_force),
        ("settling time, 2 % (s)", lambda s: s.settling_time),
    )
    for i, (kind, xlabel) in enumerate((("start", "start distance d (mm)"),
                                        ("impact", "impact velocity v (mm/s)"))):  # fmt: skip
        mine = [r for r in rows if r.kind == kind]
        base = [r for r in mine if r.variant == variants[0]]
        for j, (label, get) in enumerate(metrics):
            ax = axes[i, j]
            if kind == "impact" and j == 0:
                ax.set_axis_off()
                continue
            for side, style, name in (("one_dof", "-", "1-DOF, design mass"),
                                      ("one_dof_held", "--", "1-DOF, held mass")):  # fmt: skip
                pts = [(r.at, get(getattr(r, side))) for r in base]
                pts = [pt for pt in pts if pt[1] is not None]
                if pts:
                    ax.plot(*zip(*pts), style, color="k" if side == "one_dof" else "0.5",
                            lw=1.2, label=name)  # fmt: skip
            lost_at: list[tuple[float, str, str]] = []
            for v in variants:
                colour, marker = _MARK.get(v, ("k", "."))
                part = [r for r in mine if r.variant == v]
                pts = [(r.at, get(r.arm)) for r in part if get(r.arm) is not None]
                if pts:
                    ax.plot(*zip(*pts), marker, color=colour, ms=5, ls="none", label=f"arm: {v}")
                lost_at += [(r.at, colour, v) for r in part if get(r.arm) is None and j > 0]
                hit = [(r.at, get(r.arm)) for r in part if r.arm.bounced and get(r.arm)]
                if hit:
                    ax.plot(*zip(*hit), "o", mfc="none", mec="red", ms=12, ls="none")
            top = ax.get_ylim()[1]
            for v in dict.fromkeys(name for _, _, name in lost_at):
                xs = [x for x, _, name in lost_at if name == v]
                ax.plot(xs, [top] * len(xs), "v", color=_MARK.get(v, ("k", "."))[0], ms=7,
                        ls="none", label=f"arm: {v}, not settled")  # fmt: skip
            ax.set_ylabel(label)
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3)
        ax = axes[i, 3]
        for k, v in enumerate(variants):
            colour, marker = _MARK.get(v, ("k", "."))
            part = [r for r in mine if r.variant == v]
            step = (max(r.at for r in mine) - min(r.at for r in mine) or 1.0) / 60.0
            xs = [r.at + (k - len(variants) / 2) * step for r in part]
            ax.vlines(xs, [r.effective_mass[1] for r in part], [r.effective_mass[2] for r in part],
                      color=colour, lw=2, alpha=0.7)  # fmt: skip
            ax.plot(xs, [r.effective_mass[0] for r in part], marker, color=colour, ms=4, ls="none")
        ax.set_ylabel("Lambda_n (kg): range, at contact")
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    seen: dict = {}
    for ax in (axes[0, 1], axes[0, 2]):
        for handle, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, handle)
    axes[1, 0].legend(list(seen.values()), list(seen), fontsize=8, loc="center")
    fig.suptitle(title or "the certified starts and impacts: arm (markers) against 1-DOF (lines)")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
