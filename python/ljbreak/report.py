"""The report of a sweep: figures for every finished run and the sweep, and
``report.md`` / ``report.html`` with the results table and the figures.

Everything goes into the sweep folder: ``figures/`` (PNG, a GIF), then the
two report files, which refer to the figures by relative paths.

A deck run by hand (``lmp -in soil_layer.in -var outdir DIR``) gets the same report: DIR
(a folder with the deck's outputs: ``COMPLETED``, ``log.lammps``) is a one-run report, a
folder of several such outdirs one row and one set of figures per outdir. Each is
analysed first where it has no ``summary.json`` and ``series.npz`` yet (as ``ljbreak
analyse DIR`` does), and its ``results.csv`` is written next to the report.
"""

import html
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import figures, layout, scenario, table
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .postprocess import MIN_FRAGMENT
from .record import read_record
from .sweep import Sweep
from .table import GLOSSARY, METRICS, METRICS_3D, read_table, write_table
from .text import plural
from .units import SI_COLUMNS, SI_COLUMNS_3D, UNIT_VARS, describe, run_dimension, run_units

#: Columns of the report's table (a subset of results.csv, in this order).
COLUMNS = ("name", "status", "final_sag", "peak_sag", "broken_fraction", "broken_bonds",
           "fragments", "first_break_time", "crack_outcome", "any_bond_broken", "wall_time")
#: The deck's variables a hand run's table shows (from its log's parameter line).
HAND_RUN_PARAMS = ("preset", "size", "D", "gap", "seed")


@dataclass
class Runs:
    """What a report draws: the runs of a sweep folder, or the outdirs of hand runs.

    Attributes
    ----------
    folder : pathlib.Path
    entries : list of (str, pathlib.Path, dict or None)
        Run ID, run folder (with ``series.npz``) and summary (None: not finished).
    rows : list of dict
        The results table.
    intro : list
        The report's first blocks after its title (see :func:`sections`).
    title : str
        The report's title.
    """

    folder: Path
    entries: list
    rows: list
    intro: list = field(default_factory=list)
    title: str = "ljbreak sweep report"


def is_outdir(folder):
    """Whether ``folder`` is a soil-layer deck's outdir (its completion marker or its log)."""
    folder = Path(folder)
    return (folder / scenario.MARKER).is_file() or (folder / scenario.LOG).is_file()


def hand_run_dirs(folder):
    """The hand-run outdirs a report of ``folder`` draws: the folder itself if it is one,
    else its subfolders that are; none for a sweep folder (its ``sweep.json``)."""
    folder = Path(folder)
    if not folder.is_dir() or (folder / layout.MANIFEST).is_file():
        return []
    if is_outdir(folder):
        return [folder]
    return sorted(d for d in folder.iterdir() if d.is_dir() and is_outdir(d))


def _analysed(outdir, log):
    """The summary of a hand-run outdir, analysing it first where needed (a failure is
    recorded as a failed run, not raised)."""
    from .postprocess import summarize_run

    summary = read_json(outdir / layout.SUMMARY, default=None, corrupt=None)
    marker = outdir / scenario.MARKER
    fresh = (isinstance(summary, dict) and summary.get("status") == "ok"
             and (outdir / layout.SERIES).is_file() and marker.is_file()
             and (outdir / layout.SUMMARY).stat().st_mtime >= marker.stat().st_mtime)
    if fresh:
        return summary
    try:
        summary = summarize_run(outdir)
    except LJBreakInputError as err:
        return {"status": "failed", "reason": str(err)}
    log(f"[report] analysed {outdir} (summary.json, series.npz)")
    return summary


def _hand_runs(folder, outdirs, log):
    entries, rows = [], []
    for d in outdirs:
        summary = _analysed(d, log)
        given = read_record(d).given
        rows.append(table.row(d.name, d.name, {k: given.get(k, "") for k in HAND_RUN_PARAMS},
                              summary))
        entries.append((d.name, d, summary))
    write_table(folder / layout.TABLE, rows)
    intro = [("p", f"{plural(len(outdirs), 'run')} of the deck by hand (lmp -in soil_layer.in "
                   f"-var outdir DIR): {', '.join(str(d) for d in outdirs)}; report written "
                   f"{time.strftime('%Y-%m-%d %H:%M')}.")]
    return Runs(folder, entries, rows, intro, "ljbreak report of runs by hand")


def collect(folder, log=print):
    """The :class:`Runs` of a sweep folder or of hand-run outdirs (:func:`hand_run_dirs`).

    Raises
    ------
    LJBreakInputError
        Neither (from :meth:`ljbreak.sweep.Sweep.open`: no sweep.json, a damaged one, ...).
    """
    folder = Path(folder)
    outdirs = hand_run_dirs(folder)
    if outdirs:
        return _hand_runs(folder, outdirs, log)
    try:
        sweep = Sweep.open(folder)
    except LJBreakInputError as err:
        if folder.is_dir() and not (folder / layout.MANIFEST).exists():
            raise LJBreakInputError(
                f"{err}; nor is it a deck's outdir run by hand (no {scenario.MARKER} or "
                f"{scenario.LOG} in it or in a folder in it)") from None
        raise
    rows = read_table(folder / layout.TABLE)
    manifest = sweep.recorded
    intro = [("code_p", "Deck ", manifest["deck"],
              f" (sha256 {manifest['deck_sha256'][:12]}), {plural(len(rows), 'run')}, "
              f"{plural(manifest.get('nprocs', 1), 'MPI rank')} each; report written "
              f"{time.strftime('%Y-%m-%d %H:%M')}.")]
    entries = [(r.run_id, sweep.run_dir(r), sweep.summary(r)) for r in sweep.runs]
    return Runs(folder, entries, rows, intro)


def make_figures(folder, times=None, movie=True, log=print, runs=None):
    """Draw every figure of a sweep folder (or of hand-run outdirs, :func:`collect`).

    Parameters
    ----------
    folder : str or os.PathLike
    times : sequence of float, optional
        Snapshot times (default: t_remove and evenly to the end).
    movie : bool
        Also write a GIF of the first finished run (when Pillow is there).
    log : callable
        Receives one line per figure.
    runs : Runs, optional
        :func:`collect`'s answer for ``folder`` (default: collected now).

    Returns
    -------
    dict
        ``sweep``: list of (title, path); ``runs``: run_id to list of
        (title, path); ``notes``: list of str.
    """
    folder = Path(folder)
    runs = collect(folder, log) if runs is None else runs
    out = {"sweep": [], "runs": {}, "notes": []}
    ok = [(rid, figures.Run(rd)) for rid, rd, s in runs.entries   # each run's results loaded once
          if (s or {}).get("status") == "ok"]
    if not ok:
        out["notes"].append("no run finished successfully: no figures")
        return out
    fig_dir = folder / layout.FIGURES
    drawn = [run for _, run in ok]

    def add(where, title, path):
        where.append((title, path))
        log(f"[report] {path.relative_to(folder)}")

    add(out["sweep"], "Layer across the sweep, coloured by damage",
        figures.sweep_panels(drawn, fig_dir / "sweep-damage.png", times, "damage"))
    add(out["sweep"], "Layer across the sweep, coloured by displacement",
        figures.sweep_panels(drawn, fig_dir / "sweep-displacement.png", times, "displacement"))
    add(out["sweep"], "Midspan sag and broken bonds against time",
        figures.curves(drawn, fig_dir / "curves.png", drawn[0].results.t_remove))
    for rid, run in ok:
        _run_figures(run, fig_dir / rid, times, lambda t, p, m=out["runs"].setdefault(rid, []):
                     add(m, t, p))
    if movie:
        rid, run = ok[0]
        gif = figures.movie(run, fig_dir / rid / "movie.gif")
        if gif is None:
            out["notes"].append("movie skipped: matplotlib has no Pillow writer here")
        else:
            add(out["runs"][rid], "Movie", gif)
    return out


def _run_figures(run, base, times, add):
    add("Snapshots, damage",
        figures.snapshot_panels(run, base / "snapshots-damage.png", times, "damage"))
    add("Snapshots, displacement",
        figures.snapshot_panels(run, base / "snapshots-displacement.png", times, "displacement"))
    add("Damage map (final frame)", figures.damage_map(run, base / "damage-map.png"))
    add("Profile of the deformed layer", figures.profile_plot(run, base / "profile.png"))
    add("Energy budget", figures.energy_plot(run, base / "energy.png"))
    if figures.has_3d(run):
        add("Subsidence bowl: surface settlement against the distance from the axis",
            figures.settlement_profile(run, base / "settlement.png"))
        add("Damage from above and in the section through the axis",
            figures.damage_views_plot(run, base / "damage-views.png"))
        add("Settlement against time", figures.axis_settlement_plot(run, base / "settlement-time.png"))
        add("The last frame in 3D, cut through the axis", figures.snapshot_3d(run, base / "snapshot-3d.png"))


def sections(folder, figs, title, runs=None):
    """The report's content once, as blocks that :func:`to_markdown` and :func:`to_html` render.

    Each block is ``(kind, ...)``: ``("h", level, text)``, ``("p", text)``,
    ``("code_p", before, code, after)`` (a paragraph with one code span),
    ``("table", columns, rows)``, ``("items", [(code, text), ...])``,
    ``("image", title, relative path)``, ``("note", text)``.
    """
    folder = Path(folder)
    runs = collect(folder) if runs is None else runs
    rows = runs.rows
    # a calibration's own variables are not parameters of the physics: its units are a line
    # below, and the SI values of the shown results stand beside them
    every_si = {**SI_COLUMNS, **SI_COLUMNS_3D}
    hidden = ("run_id", "reason", *COLUMNS, *METRICS, *METRICS_3D, *every_si, *UNIT_VARS, "extra_vars")
    params = [c for c in rows[0] if c not in hidden] if rows else []
    si = [c for c in every_si if rows and c in rows[0] and every_si[c][0] in (*COLUMNS, *METRICS_3D)]
    cols = ["name", *params, *COLUMNS[1:], *si,
            *[c for c in METRICS_3D[1:] if any(c in r for r in rows)]]
    calibrations = sorted({describe(u, run_dimension(r)) for r in rows if (u := run_units(r))})
    versions = sorted({(r.get("lammps_version"), r.get("plugin_version")) for r in rows
                       if r.get("status") == "ok"})
    rel = lambda p: str(Path(p).relative_to(folder))  # noqa: E731
    failed = [r for r in rows if r["status"] != "ok"]
    out = [("h", 1, title), *runs.intro]
    out += [("p", f"LAMMPS {lv}, lj/break plugin {pv}.") for lv, pv in versions]
    out += [("p", "Units: LJ (lengths of the bond length scale, energies of D, dimensionless "
                  "time, t = 0 at the start of stage 2). Sag: drop of the midspan, positive down. "
                  f"Fragments: clusters of at least {MIN_FRAGMENT} soil particles joined by "
                  f"intact bonds."),
            *[("p", f"Calibrated (ljbreak calibrate): one LJ unit is {c}; the columns ending in "
                    "_m and _s are in metres and seconds.") for c in calibrations],
            ("h", 2, "Results"),
            ("table", cols, [[str(r.get(c, "")) for c in cols] for r in rows]),
            ("p", "The columns:"),
            ("items", [(c, GLOSSARY.get(c, "the run's -var value of this deck variable"))
                       for c in cols]),
            ("link_p", "The full table (every column explained in docs/python.md): ",
             layout.TABLE, ".")]
    if failed:
        out += [("h", 2, "Runs that did not finish"),
                ("items", [(r["run_id"], f"{r['status']}: {r.get('reason', '')}") for r in failed])]
    out.append(("h", 2, "Across the sweep"))
    for t, p in figs["sweep"]:
        out += [("h", 3, t), ("image", t, rel(p))]
    for rid, items in figs["runs"].items():
        out.append(("h", 2, ("Run ", rid)))
        for t, p in items:
            out += [("h", 3, t), ("image", t, rel(p))]
    out += [("note", note) for note in figs["notes"]]
    return out


def to_markdown(blocks):
    """The blocks of :func:`sections` as Markdown."""
    md = []
    for kind, *v in blocks:
        if kind == "h":
            text = v[1] if isinstance(v[1], str) else f"{v[1][0]}`{v[1][1]}`"
            md += ["#" * v[0] + " " + text, ""]
        elif kind == "p":
            md += [v[0], ""]
        elif kind == "code_p":
            md += [f"{v[0]}`{v[1]}`{v[2]}", ""]
        elif kind == "link_p":
            md += [f"{v[0]}[{v[1]}]({v[1]}){v[2]}", ""]
        elif kind == "table":
            cols, rows = v
            md += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
            md += ["| " + " | ".join(c or "-" for c in row) + " |" for row in rows]
            md.append("")
        elif kind == "items":
            md += [f"- `{code}`: {text}" for code, text in v[0]] + [""]
        elif kind == "image":
            md += [f"![{v[0]}]({v[1]})", ""]
        elif kind == "note":
            md += [f"> {v[0]}", ""]
    return "\n".join(md) + "\n"


def to_html(blocks, title):
    """The blocks of :func:`sections` as one HTML page."""
    e = html.escape
    h = ["<!doctype html><html><head><meta charset='utf-8'>",
         f"<title>{e(title)}</title><style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}"
         "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}"
         "img{max-width:100%}</style></head><body>"]
    for kind, *v in blocks:
        if kind == "h":
            text = e(v[1]) if isinstance(v[1], str) else f"{e(v[1][0])}<code>{e(v[1][1])}</code>"
            h.append(f"<h{v[0]}>{text}</h{v[0]}>")
        elif kind == "p":
            h.append(f"<p>{e(v[0])}</p>")
        elif kind == "code_p":
            h.append(f"<p>{e(v[0])}<code>{e(v[1])}</code>{e(v[2])}</p>")
        elif kind == "link_p":
            h.append(f"<p>{e(v[0])}<a href='{e(v[1])}'>{e(v[1])}</a>{e(v[2])}</p>")
        elif kind == "table":
            cols, rows = v
            h.append("<table><tr>" + "".join(f"<th>{e(c)}</th>" for c in cols) + "</tr>")
            h += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in rows]
            h.append("</table>")
        elif kind == "items":
            h.append("<ul>" + "".join(f"<li><code>{e(code)}</code>: {e(text)}</li>"
                                      for code, text in v[0]) + "</ul>")
        elif kind == "image":
            h.append(f"<img src='{e(v[1])}' alt='{e(v[0])}'>")
        elif kind == "note":
            h.append(f"<p><em>{e(v[0])}</em></p>")
    h.append("</body></html>")
    return "\n".join(h) + "\n"


def write_report(folder, figs=None, title="ljbreak sweep report", runs=None):
    """Write ``report.md`` and ``report.html`` for a sweep folder.

    Parameters
    ----------
    folder : str or os.PathLike
    figs : dict, optional
        :func:`make_figures` output (default: draw them now).
    title : str
    runs : Runs, optional
        :func:`collect`'s answer for ``folder`` (default: collected now).

    Returns
    -------
    tuple of pathlib.Path
        ``(report.md, report.html)``.
    """
    folder = Path(folder)
    runs = collect(folder) if runs is None else runs
    figs = make_figures(folder, runs=runs) if figs is None else figs
    blocks = sections(folder, figs, title, runs)
    md_path, html_path = folder / layout.REPORT_MD, folder / layout.REPORT_HTML
    write_atomic(md_path, to_markdown(blocks))
    write_atomic(html_path, to_html(blocks, title))
    return md_path, html_path
