"""The report of a sweep: figures for every finished run and the sweep, and
``report.md`` / ``report.html`` with the results table and the figures.

Everything goes into the sweep folder: ``figures/`` (PNG, a GIF), then the
two report files, which refer to the figures by relative paths.
"""

import html
import time
from pathlib import Path

from . import figures
from .errors import LJBreakInputError
from .fileio import read_json
from .postprocess import MIN_FRAGMENT
from .sweep import read_table

#: Columns of the report's table (a subset of results.csv, in this order).
COLUMNS = ("name", "status", "final_sag", "peak_sag", "broken_fraction", "broken_bonds",
           "fragments", "first_break_time", "outcome", "wall_time")


def _runs(folder):
    manifest = folder / "sweep.json"
    if not manifest.is_file():
        raise LJBreakInputError(f"{folder}: no sweep.json: not a sweep folder")
    runs = read_json(manifest).get("runs")
    if not isinstance(runs, list):
        raise LJBreakInputError(f"{manifest}: damaged sweep manifest (no list of runs)")
    return runs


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
    for r in _runs(folder):
        rd = folder / "runs" / r["run_id"]
        s = read_json(rd / "summary.json", corrupt={})
        if s.get("status") == "ok":
            ok.append((r, rd, s))
    if not ok:
        out["notes"].append("no run finished successfully: no figures")
        return out
    fig_dir = folder / "figures"
    t_remove = ok[0][2].get("t_remove")
    dirs = [rd for _, rd, _ in ok]
    frames = {rd: figures.RunFrames(rd) for rd in dirs}       # index each dump once

    def add(where, title, path):
        where.append((title, path))
        log(f"[report] {path.relative_to(folder)}")

    add(out["sweep"], "Layer across the sweep, coloured by damage",
        figures.sweep_panels(list(frames.values()), fig_dir / "sweep-damage.png", times, "damage"))
    add(out["sweep"], "Layer across the sweep, coloured by displacement",
        figures.sweep_panels(list(frames.values()), fig_dir / "sweep-displacement.png", times,
                             "displacement"))
    add(out["sweep"], "Midspan sag and broken bonds against time",
        figures.curves(dirs, fig_dir / "curves.png", t_remove))
    for r, rd, s in ok:
        mine = out["runs"].setdefault(r["run_id"], [])
        base = fig_dir / r["run_id"]
        add(mine, "Snapshots, damage",
            figures.snapshot_panels(frames[rd], base / "snapshots-damage.png", times, "damage"))
        add(mine, "Snapshots, displacement",
            figures.snapshot_panels(frames[rd], base / "snapshots-displacement.png", times, "displacement"))
        add(mine, "Damage map (final frame)", figures.damage_map(rd, base / "damage-map.png"))
        add(mine, "Profile of the deformed layer", figures.profile_plot(rd, base / "profile.png"))
        add(mine, "Energy budget", figures.energy_plot(rd, base / "energy.png"))
    if movie:
        r, rd, _ = ok[0]
        gif = figures.movie(frames[rd], fig_dir / r["run_id"] / "movie.gif")
        if gif is None:
            out["notes"].append("movie skipped: matplotlib has no Pillow writer here")
        else:
            add(out["runs"][r["run_id"]], "Movie", gif)
    return out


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
    rows = read_table(folder / "results.csv")
    manifest = read_json(folder / "sweep.json")
    params = [c for c in rows[0] if c not in ("run_id", "reason", *COLUMNS)
              and c not in ("lammps_version", "plugin_version")] if rows else []
    cols = ["name", *params, *COLUMNS[1:]]
    versions = sorted({(r.get("lammps_version"), r.get("plugin_version")) for r in rows
                       if r.get("status") == "ok"})
    rel = lambda p: str(Path(p).relative_to(folder))  # noqa: E731
    failed = [r for r in rows if r["status"] not in ("ok",)]

    md = [f"# {title}", "",
          f"Deck `{manifest['deck']}` (sha256 {manifest['deck_sha256'][:12]}), "
          f"{len(rows)} runs, {manifest.get('nprocs', 1)} MPI rank(s) each; "
          f"report written {time.strftime('%Y-%m-%d %H:%M')}.", ""]
    for lv, pv in versions:
        md.append(f"LAMMPS {lv}, lj/break plugin {pv}.")
    md += ["", "Units: LJ (lengths of the bond length scale, energies of D, dimensionless time, "
           "t = 0 at the start of stage 2). Sag: drop of the midspan, positive down. "
           f"Fragments: clusters of at least {MIN_FRAGMENT} soil particles joined by intact bonds.", "",
           "## Results", "",
           "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        md.append("| " + " | ".join(str(r.get(c, "")) or "-" for c in cols) + " |")
    md += ["", "The full table: [results.csv](results.csv)."]
    if failed:
        md += ["", "## Runs that did not finish", ""]
        md += [f"- `{r['run_id']}`: {r['status']}: {r.get('reason', '')}" for r in failed]
    md += ["", "## Across the sweep", ""]
    for t, p in figs["sweep"]:
        md += [f"### {t}", "", f"![{t}]({rel(p)})", ""]
    for rid, items in figs["runs"].items():
        md += [f"## Run `{rid}`", ""]
        for t, p in items:
            md += [f"### {t}", "", f"![{t}]({rel(p)})", ""]
    for note in figs["notes"]:
        md += [f"> {note}", ""]
    md_path = folder / "report.md"
    md_path.write_text("\n".join(md) + "\n")

    e = html.escape
    h = ["<!doctype html><html><head><meta charset='utf-8'>",
         f"<title>{e(title)}</title><style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}"
         "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}"
         "img{max-width:100%}</style></head><body>", f"<h1>{e(title)}</h1>",
         f"<p>Deck <code>{e(manifest['deck'])}</code>, {len(rows)} runs. "
         + " ".join(f"LAMMPS {e(str(lv))}, plugin {e(str(pv))}." for lv, pv in versions) + "</p>",
         f"<p>Units: LJ; sag positive down; fragments: clusters of at least {MIN_FRAGMENT} soil particles "
         "joined by intact bonds.</p>",
         "<h2>Results</h2><table><tr>" + "".join(f"<th>{e(c)}</th>" for c in cols) + "</tr>"]
    for r in rows:
        h.append("<tr>" + "".join(f"<td>{e(str(r.get(c, '')))}</td>" for c in cols) + "</tr>")
    h.append("</table><p><a href='results.csv'>results.csv</a></p>")
    if failed:
        h.append("<h2>Runs that did not finish</h2><ul>" + "".join(
            f"<li><code>{e(r['run_id'])}</code>: {e(r.get('reason', ''))}</li>" for r in failed) + "</ul>")
    h.append("<h2>Across the sweep</h2>")
    for t, p in figs["sweep"]:
        h.append(f"<h3>{e(t)}</h3><img src='{e(rel(p))}' alt='{e(t)}'>")
    for rid, items in figs["runs"].items():
        h.append(f"<h2>Run <code>{e(rid)}</code></h2>")
        for t, p in items:
            h.append(f"<h3>{e(t)}</h3><img src='{e(rel(p))}' alt='{e(t)}'>")
    for note in figs["notes"]:
        h.append(f"<p><em>{e(note)}</em></p>")
    h.append("</body></html>")
    html_path = folder / "report.html"
    html_path.write_text("\n".join(h) + "\n")
    return md_path, html_path
