"""A study's report: one self-contained HTML page to print or attach to a lab notebook.

The study page shows it (``#/studies/ID/report``) and ``dogbo study report ID`` writes it, both from
``GET /studies/{id}/report``, so the page, the file and the printout are the same document: the settings, the best
controller with its parameters and units, the cost history, the model's leave-one-out check and every trial.
Nothing in it runs a script; its chart is inline SVG in the palette of the study page's plots.
"""

from __future__ import annotations

import html
import math
import re
import unicodedata
from collections.abc import Iterable, Sequence
from datetime import UTC, datetime

from dogbo_sim.spaces import get_space
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.core.errors import ServiceError
from dogbo.grids.models import Grid
from dogbo.studies.models import Study
from dogbo.studies.schemas import CHOICE_HELP
from dogbo.trials import lifecycle
from dogbo.trials.models import Trial
from dogbo.trials.phis import PHI_NAMES, phis

# The study page's palette (frontend/src/study/svgplot.ts): walked, fell, ink, muted.
WALKED, FELL, INK, MUTED = "#2471a3", "#c0392b", "#1d2329", "#66707a"
# Up to this many parameters get a column each in the trials table; beyond, one cell lists them in order.
PARAM_COLUMNS = 9

STYLE = f"""
body {{ font: 13px/1.45 system-ui, sans-serif; color: {INK}; margin: 24px auto; max-width: 1100px; padding: 0 16px; }}
h1 {{ font-size: 20px; margin: 0 0 4px; }}
h2 {{ font-size: 15px; margin: 22px 0 6px; border-bottom: 1px solid #d9dde2; }}
.muted {{ color: {MUTED}; }} table {{ border-collapse: collapse; }} td, th {{ padding: 2px 8px; text-align: left; }}
th {{ font-weight: 600; }} .num {{ text-align: right; font-variant-numeric: tabular-nums; }}
table.trials {{ width: 100%; font-size: 12px; }} table.trials tr:nth-child(even) td {{ background: #f4f6f8; }}
table.trials th {{ border-bottom: 1px solid #aab2bb; position: sticky; top: 0; background: #fff; }}
.fell {{ color: {FELL}; }} .walked {{ color: {WALKED}; }}
.params {{ font-family: ui-monospace, monospace; font-size: 11px; }}
section {{ break-inside: avoid; }}
@media print {{ body {{ margin: 0; max-width: none; }} table.trials th {{ position: static; }} }}
"""


def _e(value: object) -> str:
    return html.escape(str(value), quote=True)


def _n(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}g}" if abs(value) >= 1e4 else f"{value:.{digits}f}".rstrip("0").rstrip(".") or "0"


def _rows(pairs: Iterable[tuple[str, str]]) -> str:
    return "".join(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>" for k, v in pairs)


def slug(name: str) -> str:
    """The study's name as a file name's part (the UI's downloads use the same rule: ``download.ts``)."""
    plain = "".join(c for c in unicodedata.normalize("NFKD", name.lower()) if not "\u0300" <= c <= "\u036f")
    return re.sub(r"[^a-z0-9]+", "_", plain).strip("_")[:40] or "study"


def file_name_for(study_id: int, name: str) -> str:
    return f"study_{study_id}_{slug(name)}_report.html"


def outcome(trial: Trial) -> str:
    if trial.fell is None:
        return ""
    return "fell" if trial.fell else "walked"


def _settings(session: Session, study: Study) -> str:
    grid = session.get(Grid, study.grid_id) if study.grid_id is not None else None
    grid_text = "none (random or manual trials only)" if grid is None else (
        f"{grid.size:,} points, {grid.seconds:g} s a point on profile {_e(grid.profile)}"
        f"{f', {grid.variants} model variants a walker' if grid.variants else ''} ({_e(grid.status)})")
    robot = study.robot or {}
    robot_text = _e(robot.get("kind", "stand-in")) + "".join(
        f", {_e(k)} {_e(v)}" for k, v in robot.items() if k not in ("kind", "token") and not isinstance(v, dict))
    return _rows([
        ("space", f"{_e(study.space)} ({get_space(study.space).dim} parameters)"),
        *((label, f"{_e(value)}: <span class=muted>{_e(CHOICE_HELP[field].get(value, ''))}</span>")
          for label, field, value in (("kernel", "kernel", study.kernel),
                                      ("acquisition", "acquisition", study.acquisition),
                                      ("hyperparameters", "hyper_policy", study.hyper_policy),
                                      ("cost", "cost_kind", study.cost_kind))),
        ("fall risk", f"at most {study.fall_risk:.0%} predicted fall a proposal"),
        ("trial profile", f"{_e(study.profile)}, {study.seconds:g} s"),
        ("grid", grid_text),
        ("trial budget", str(study.trial_budget)),
        ("known controller's neighbourhood", f"{study.neighbourhood} trials"),
        ("seed", str(study.seed)),
        ("robot", robot_text),
        ("status", _e(study.status)),
        ("created", study.created_at.strftime("%Y-%m-%d %H:%M UTC")),
    ])


def _counted(trials: Sequence[Trial]) -> list[Trial]:
    """The trials the best cost counts: scored (completed, or aborted and scored as a fall) and not excluded."""
    return [t for t in trials if t.status in lifecycle.SCORED and t.cost is not None and not t.excluded]


def _best(study: Study, trials: Sequence[Trial]) -> str:
    counted = _counted(trials)
    if not counted:
        return "<p class=muted>No scored trial yet.</p>"
    best = min(counted, key=lambda t: (t.cost, t.number))
    space = get_space(study.space)
    values = phis(best.proposal, best.preview, best.phi_hw, best.phi_hw_window)
    head = (f"<p>Trial <b>#{best.number}</b> ({_e(best.origin)}): cost <b>{_n(best.cost)}</b>, "
            f"<span class={outcome(best)}>{outcome(best)}</span>"
            f"{f' at x = {_n(best.x_fall, 2)} m' if best.fell and best.x_fall is not None else ''}; "
            + "; ".join(f"{k} {_n(v, 4)}" for k, v in values.items() if v is not None) + ".</p>")
    params = "".join(
        f"<tr><th>{_e(p.name)}</th><td class=num>{_n(v, 4)}</td><td>{_e(p.unit)}</td>"
        f"<td class='num muted'>{_n(lo, 4)} … {_n(hi, 4)}</td></tr>"
        for p, v, lo, hi in zip(space.parameters, best.params, study.safe_lower, study.safe_upper, strict=True))
    return (head + "<table><tr><th>parameter</th><th class=num>value</th><th>unit</th>"
            f"<th class=num>safe box</th></tr>{params}</table>")


def history_svg(trials: Sequence[Trial], width: int = 720, height: int = 240) -> str:
    """Each scored trial's cost (a dot if it walked, a triangle if it fell) and the best so far (a step line), on a
    log axis: a fall costs up to 100 and a good walk a few, and both must read."""
    counted = _counted(trials)
    if not counted:
        return "<p class=muted>No scored trial yet.</p>"
    left, right, top, bottom = 52, width - 12, 10, height - 30
    numbers = [t.number for t in trials] or [1]
    lo_n, hi_n = min(numbers), max(max(numbers), min(numbers) + 1)
    costs = [max(t.cost, 1e-3) for t in counted]
    lo_c, hi_c = math.log10(max(min(costs) * 0.8, 1e-3)), math.log10(max(costs) * 1.25)
    hi_c = max(hi_c, lo_c + 0.5)

    def x(n: float) -> float:
        return left + (n - lo_n) / (hi_n - lo_n) * (right - left)

    def y(c: float) -> float:
        return bottom - (math.log10(max(c, 1e-3)) - lo_c) / (hi_c - lo_c) * (bottom - top)

    parts = [f"<rect x={left} y={top} width={right - left} height={bottom - top} fill=none stroke='#aab2bb'/>"]
    for decade in range(math.floor(lo_c), math.ceil(hi_c) + 1):
        for m in (1, 2, 5):
            c = m * 10.0 ** decade
            if lo_c <= math.log10(c) <= hi_c:
                parts.append(f"<line x1={left} x2={right} y1={y(c):.1f} y2={y(c):.1f} stroke='#e4e7eb'/>"
                             f"<text x={left - 4} y={y(c) + 4:.1f} text-anchor=end fill='{MUTED}'>{_n(c, 3)}</text>")
    for n in sorted({lo_n, hi_n, *range(lo_n, hi_n + 1, max(1, (hi_n - lo_n) // 8))}):
        parts.append(f"<text x={x(n):.1f} y={bottom + 14} text-anchor=middle fill='{MUTED}'>{n}</text>")
    best, steps = math.inf, []
    for t in sorted(counted, key=lambda t: t.number):
        best = min(best, t.cost)
        steps.append((x(t.number), y(best)))
    (x0, y0), rest = steps[0], steps[1:]
    path = f"M{x0:.1f} {y0:.1f}" + "".join(f" H{px:.1f} V{py:.1f}" for px, py in rest)
    parts.append(f"<path d='{path} H{right}' fill='none' stroke='{INK}' stroke-width='1.5'/>")
    for t in counted:
        px, py = x(t.number), y(t.cost)
        tip = f"<title>#{t.number}: cost {_n(t.cost)} ({outcome(t)})</title>"
        if t.fell:
            triangle = f"M{px:.1f} {py - 5:.1f} L{px + 4.5:.1f} {py + 3:.1f} L{px - 4.5:.1f} {py + 3:.1f} Z"
            parts.append(f"<path d='{triangle}' fill='{FELL}'>{tip}</path>")
        else:
            parts.append(f"<circle cx={px:.1f} cy={py:.1f} r=3.5 fill='{WALKED}'>{tip}</circle>")
    parts.append(f"<text x={(left + right) / 2} y={height - 4} text-anchor=middle fill='{MUTED}'>trial</text>"
                 f"<text transform='translate(12 {(top + bottom) / 2}) rotate(-90)' text-anchor=middle "
                 f"fill='{MUTED}'>cost (log)</text>")
    legend = (f"<p class=muted><span class=walked>●</span> walked &nbsp; <span class=fell>▲</span> fell &nbsp; "
              f"— best so far ({len(counted)} scored trial{'' if len(counted) == 1 else 's'})</p>")
    return (f"<svg role=img aria-label='cost by trial' viewBox='0 0 {width} {height}' width={width} height={height} "
            f"font-size=11>{''.join(parts)}</svg>{legend}")


def _model_check(session: Session, study: Study) -> str:
    from dogbo.studies import diagnostics  # the optimizer (torch): not for ``dogbo study report``'s file name

    try:
        model = diagnostics.study_model(session, study)
    except ServiceError as exc:
        return f"<p class=muted>No model check: {_e(exc.message)}</p>"
    loo = model.loo
    return (f"<p><b>{_e(loo.verdict)}</b></p><table>"
            + _rows([("leave-one-out RMSE", f"{_n(loo.rmse)} (cost units)"),
                     ("rank correlation", _n(loo.spearman, 2)),
                     ("trials checked", str(len(model.trials)))])
            + f"</table><p class=muted>Trustworthy means at least {diagnostics.TRUST_MIN_TRIALS} scored trials and a "
              f"rank correlation of at least {diagnostics.TRUST_MIN_SPEARMAN} between each trial's cost and the "
              "model's prediction of it without that trial.</p>")


def _trials_table(study: Study, trials: Sequence[Trial]) -> str:
    space = get_space(study.space)
    wide = space.dim > PARAM_COLUMNS
    phi_names = list(PHI_NAMES)
    head = ["#", "status", "origin", "outcome", "cost", *phi_names]
    param_head = ([f"parameters ({', '.join(space.names)})"] if wide
                  else [f"{p.name} ({p.unit})" if p.unit else p.name for p in space.parameters])
    cells = "".join(f"<th>{_e(h)}</th>" for h in [*head, *param_head, "notes"])
    body = []
    for t in trials:
        values = phis(t.proposal, t.preview, t.phi_hw, t.phi_hw_window)
        status = t.status + (" (excluded)" if t.excluded else "") + (" (withdrawn)" if t.withdrawn else "")
        row = [f"<td class=num>{t.number}</td>", f"<td>{_e(status)}</td>", f"<td>{_e(t.origin)}</td>",
               f"<td class={outcome(t)}>{outcome(t)}</td>", f"<td class=num>{_n(t.cost)}</td>",
               *(f"<td class=num>{_n(values[k], 4)}</td>" for k in phi_names)]
        if wide:
            row.append(f"<td class=params>{' '.join(_n(v, 3) for v in t.params)}</td>")
        else:
            row.extend(f"<td class=num>{_n(v, 4)}</td>" for v in t.params)
        row.append(f"<td>{_e(t.notes)}</td>")
        body.append(f"<tr>{''.join(row)}</tr>")
    phi_doc = "; ".join(f"{k}: {v}" for k, v in PHI_NAMES.items())
    return (f"<table class=trials><thead><tr>{cells}</tr></thead><tbody>{''.join(body)}</tbody></table>"
            f"<p class=muted>{_e(phi_doc)}.</p>")


def render(session: Session, study: Study, now: datetime | None = None) -> str:
    trials = list(session.scalars(select(Trial).where(Trial.study_id == study.id).order_by(Trial.number)))
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.status] = counts.get(t.status, 0) + 1
    falls = sum(1 for t in _counted(trials) if t.fell)
    stamp = (now or datetime.now(UTC)).strftime("%Y-%m-%d %H:%M UTC")
    summary = ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) or "no trials"
    title = f"Study {study.id}: {study.name}"
    return f"""<!doctype html>
<html lang=en><head><meta charset=utf-8><title>{_e(title)} (DoG-BO report)</title>
<meta name=viewport content="width=device-width, initial-scale=1"><style>{STYLE}</style></head>
<body data-file="{_e(file_name_for(study.id, study.name))}">
<header><h1 id=report-title>{_e(title)}</h1>
<p class=muted>DoG-BO study report, made {stamp}. {len(trials)} trials: {_e(summary)}; {falls} fell on the robot.</p>
</header>
<section id=report-settings><h2>Settings</h2><table>{_settings(session, study)}</table></section>
<section id=report-best><h2>Best controller</h2>{_best(study, trials)}</section>
<section id=report-history><h2>History</h2>{history_svg(trials)}</section>
<section id=report-model><h2>The model's check</h2>{_model_check(session, study)}</section>
<section id=report-trials><h2>Trials</h2>{_trials_table(study, trials)}</section>
</body></html>
"""
