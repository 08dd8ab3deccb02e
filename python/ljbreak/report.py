"""The report of a sweep: figures for every finished run and the sweep, and
``report.md`` / ``report.html`` with the results table and the figures.

Everything goes into the sweep folder: ``figures/`` (PNG, a GIF), then the
two report files, which refer to the figures by relative paths.
"""

import html
import time
from pathlib import Path

from . import figures, layout
from .fileio import write_atomic
from .postprocess import MIN_FRAGMENT
from .sweep import Sweep
from .table import read_table

#: Columns of the report's table (a subset of results.csv, in this order).
COLUMNS = ("name", "status", "final_sag", "peak_sag", "broken_fraction", "broken_bonds",
           "fragments", "first_break_time", "outcome", "wall_time")


def make_figures(folder, times=None, movie=True, log=print):
    """Draw every figure of a sweep folder.

    Parameters
    ----------
    folder : str or os.PathLike
    times : sequence of float, optional
        Snapshot times (default: t_remove and evenly to the end).
    movie : bool
        Also write a GIF of the first finished run (when Pillow is there).
    log : callable
        Receives one line per figure.

    Returns
    -------
    dict
        ``sweep``: list of (title, path); ``runs``: run_id to list of
        (title, path); ``notes``: list of str.
    """
    folder = Path(folder)
    out = {"sweep": [], "runs": {}, "notes": []}
    ok = []
    sweep = Sweep.open(folder)
    for r in sweep.runs:
        rd = sweep.run_dir(r)
        if (sweep.summary(r) or {}).get("status") == "ok":
            ok.append((r, figures.Run(rd)))      # each run's results loaded once
    if not ok:
        out["notes"].append("no run finished successfully: no figures")
        return out
    fig_dir = folder / layout.FIGURES
    runs = [run for _, run in ok]

    def add(where, title, path):
        where.append((title, path))
        log(f"[report] {path.relative_to(folder)}")

    add(out["sweep"], "Layer across the sweep, coloured by damage",
        figures.sweep_panels(runs, fig_dir / "sweep-damage.png", times, "damage"))
    add(out["sweep"], "Layer across the sweep, coloured by displacement",
        figures.sweep_panels(runs, fig_dir / "sweep-displacement.png", times, "displacement"))
    add(out["sweep"], "Midspan sag and broken bonds against time",
        figures.curves(runs, fig_dir / "curves.png", runs[0].results.t_remove))
    for r, run in ok:
        mine = out["runs"].setdefault(r.run_id, [])
        base = fig_dir / r.run_id
        add(mine, "Snapshots, damage",
            figures.snapshot_panels(run, base / "snapshots-damage.png", times, "damage"))
        add(mine, "Snapshots, displacement",
            figures.snapshot_panels(run, base / "snapshots-displacement.png", times, "displacement"))
        add(mine, "Damage map (final frame)", figures.damage_map(run, base / "damage-map.png"))
        add(mine, "Profile of the deformed layer", figures.profile_plot(run, base / "profile.png"))
        add(mine, "Energy budget", figures.energy_plot(run, base / "energy.png"))
    if movie:
        r, run = ok[0]
        gif = figures.movie(run, fig_dir / r.run_id / "movie.gif")
        if gif is None:
            out["notes"].append("movie skipped: matplotlib has no Pillow writer here")
        else:
            add(out["runs"][r.run_id], "Movie", gif)
    return out


def sections(folder, figs, title):
    """The report's content once, as blocks that :func:`to_markdown` and :func:`to_html` render.

    Each block is ``(kind, ...)``: ``("h", level, text)``, ``("p", text)``,
    ``("code_p", before, code, after)`` (a paragraph with one code span),
    ``("table", columns, rows)``, ``("items", [(code, text), ...])``,
    ``("image", title, relative path)``, ``("note", text)``.
    """
    folder = Path(folder)
    rows = read_table(folder / layout.TABLE)
    manifest = Sweep.open(folder).recorded
    params = [c for c in rows[0] if c not in ("run_id", "reason", *COLUMNS)
              and c not in ("lammps_version", "plugin_version")] if rows else []
    cols = ["name", *params, *COLUMNS[1:]]
    versions = sorted({(r.get("lammps_version"), r.get("plugin_version")) for r in rows
                       if r.get("status") == "ok"})
    rel = lambda p: str(Path(p).relative_to(folder))  # noqa: E731
    failed = [r for r in rows if r["status"] != "ok"]
    out = [("h", 1, title),
           ("code_p", "Deck ", manifest["deck"],
            f" (sha256 {manifest['deck_sha256'][:12]}), {len(rows)} runs, "
            f"{manifest.get('nprocs', 1)} MPI rank(s) each; report written "
            f"{time.strftime('%Y-%m-%d %H:%M')}.")]
    out += [("p", f"LAMMPS {lv}, lj/break plugin {pv}.") for lv, pv in versions]
    out += [("p", "Units: LJ (lengths of the bond length scale, energies of D, dimensionless "
                  "time, t = 0 at the start of stage 2). Sag: drop of the midspan, positive down. "
                  f"Fragments: clusters of at least {MIN_FRAGMENT} soil particles joined by "
                  f"intact bonds."),
            ("h", 2, "Results"),
            ("table", cols, [[str(r.get(c, "")) for c in cols] for r in rows]),
            ("link_p", "The full table: ", layout.TABLE, ".")]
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


def write_report(folder, figs=None, title="ljbreak sweep report"):
    """Write ``report.md`` and ``report.html`` for a sweep folder.

    Parameters
    ----------
    folder : str or os.PathLike
    figs : dict, optional
        :func:`make_figures` output (default: draw them now).
    title : str

    Returns
    -------
    tuple of pathlib.Path
        ``(report.md, report.html)``.
    """
    folder = Path(folder)
    figs = make_figures(folder) if figs is None else figs
    blocks = sections(folder, figs, title)
    md_path, html_path = folder / layout.REPORT_MD, folder / layout.REPORT_HTML
    write_atomic(md_path, to_markdown(blocks))
    write_atomic(html_path, to_html(blocks, title))
    return md_path, html_path
