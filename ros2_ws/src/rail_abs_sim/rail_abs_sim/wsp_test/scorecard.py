"""A scorecard written out: JSON (everything but the figures and wall times' noise), Markdown with
the figures as PNG files beside it, and one self-contained HTML page (figures embedded)."""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rail_abs_sim.sweep.output import write_bytes, write_text
from rail_abs_sim.wsp_test.battery import FIGURE, CaseScore, Scorecard
from rail_abs_sim.wsp_test.programme import programme_hash

# the scorecard's columns: metric, heading, format
COLUMNS = (
    ("stopping_distance", "stop (m)", "{:.1f}"),
    ("stopping_distance_extension", "ext. (%)", "{:+.1f}"),
    ("mean_deceleration", "decel (m/s²)", "{:.3f}"),
    ("adhesion_utilisation", "adh. util.", "{:.3f}"),
    ("wheel_lock_time_max", "lock max (s)", "{:.2f}"),
    ("lock_slide_distance_max", "lock slide (m)", "{:.1f}"),
    ("time_above_slip_threshold", "slip > thr (s)", "{:.2f}"),
    ("air_vented", "air (m³ free)", "{:.4f}"),
    ("vent_cycles", "vents", "{:.0f}"),
    ("supervision_events", "superv.", "{:.0f}"),
    ("max_y_q", "Y/Q max", "{:.3f}"),
)
REFERENCE_HEAD = "reference (m)"  # the oracle's shortest stop, and its strategy
AXLE_METRICS = ("slide_time_max_axle", "wheel_lock_time_axle", "lock_slide_distance_axle")


def scorecard_dict(card: Scorecard) -> dict[str, Any]:
    """The scorecard as plain data: the JSON's content."""
    extensions = [_number(c.metrics.get("stopping_distance_extension")) for c in card.cases]
    finite = [e for e in extensions if e is not None]
    return {
        "programme": card.programme.name,
        "programme_hash": programme_hash(card.programme),
        "controller": card.controller.name,
        "params": dict(card.controller.params),
        "truth_inputs": card.controller.truth_inputs,
        "node": list(card.controller.node),
        "graph": card.graph,
        "reference": [
            {"name": s.name, "params": dict(s.params)} for s in card.programme.strategies
        ],
        "summary": {
            "cases": len(card.cases),
            "passed": card.passed,
            "mean_extension": sum(finite) / len(finite) if finite else None,
            "max_extension": max(finite, default=None),
        },
        "cases": [_case_dict(case) for case in card.cases],
    }


def _case_dict(case: CaseScore) -> dict[str, Any]:
    return {
        "name": case.name,
        "description": case.description,
        "passed": case.passed,
        "error": case.metrics.get("error", ""),
        "criteria": [
            {
                "metric": c.metric,
                "bound": c.bound,
                "limit": c.limit,
                "source": c.source,
                "value": _number(value),
                "passed": ok,
            }
            for c, value, ok in case.verdicts
        ],
        "metrics": _metrics(case.metrics),
        "oracle": _metrics(case.oracle),
        "reference": case.reference,
        "references": {name: _reference(row) for name, row in case.references.items()},
    }


def _reference(row: Mapping[str, Any]) -> dict[str, Any]:
    """One oracle strategy's stop and its error, if it raised."""
    return {"stopping_distance": _number(row.get("stopping_distance")), "error": row.get("error")}


def _metrics(row: Mapping[str, Any]) -> dict[str, Any]:
    """The row's numbers, the figure and the outcome's free text left out."""
    skip = {FIGURE, "key", "case", "error"}
    return {
        k: _number(v) if isinstance(v, int | float) else v for k, v in row.items() if k not in skip
    }


def _number(value: Any) -> float | None:
    """JSON-ready: NaN is null."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return float(value)


def write_scorecard(card: Scorecard, out: Path) -> list[Path]:
    """scorecard.json, scorecard.md with figures/<case>.png, scorecard.html; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    data = scorecard_dict(card)
    paths = [out / "scorecard.json", out / "scorecard.md", out / "scorecard.html"]
    write_text(paths[0], json.dumps(data, indent=1, sort_keys=True) + "\n")
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    for case in card.cases:
        if case.metrics.get(FIGURE):
            write_bytes(figures / f"{case.name}.png", base64.b64decode(case.metrics[FIGURE]))
    write_text(paths[1], markdown(card, data))
    write_text(paths[2], page(card, data))
    return paths


def _cell(value: Any, form: str) -> str:
    number = _number(value) if isinstance(value, int | float) or value is None else None
    return "–" if number is None else form.format(number)


def _verdict_text(case: CaseScore) -> str:
    if case.metrics.get("error"):
        return f"error: {case.metrics['error']}"
    failed = [
        f"{c.metric} {_cell(v, '{:.4g}')} {'>' if c.bound == 'max' else '<'} {c.limit:g}"
        for c, v, ok in case.verdicts
        if not ok
    ]
    return "; ".join(failed)


def _summary_line(card: Scorecard, data: Mapping[str, Any]) -> str:
    summary = data["summary"]
    mean = summary["mean_extension"]
    mean_text = "–" if mean is None else f"{mean:+.1f} %"
    truth = card.controller.truth_inputs
    view = "its plugin's default" if truth is None else ("truth" if truth else "measured only")
    view = "its own node's" if card.controller.node else view
    mode = "through the ROS node graph" if card.graph else "in process"
    return (
        f"**{card.controller.name}** ({view} inputs, {mode}) on programme "
        f"**{card.programme.name}**: {summary['passed']} of {summary['cases']} cases passed; "
        f"mean stopping-distance extension over the reference {mean_text}."
    )


def _reference_text(case: CaseScore) -> str:
    """The reference's stop and the strategy it came from."""
    return f"{_cell(case.oracle.get('stopping_distance'), '{:.1f}')} ({case.reference})"


def _references_line(case: CaseScore) -> str:
    stops = ", ".join(
        f"{name} {_cell(row.get('stopping_distance'), '{:.1f}')} m"
        for name, row in case.references.items()
    )
    return f"- the oracle's strategies: {stops}; the reference is {case.reference}"


def markdown(card: Scorecard, data: Mapping[str, Any]) -> str:
    head = ["case", "pass", *(h for _, h, _ in COLUMNS), REFERENCE_HEAD, "failed criteria"]
    lines = [
        f"# WSP test scorecard: {card.controller.name}",
        "",
        _summary_line(card, data),
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for case in card.cases:
        cells = [
            case.name,
            "pass" if case.passed else "**FAIL**",
            *(_cell(case.metrics.get(m), f) for m, _, f in COLUMNS),
            _reference_text(case),
            _verdict_text(case),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Criteria (limit, source) and the figures of each case:", ""]
    for case in card.cases:
        lines.append(f"## {case.name}\n\n{case.description}\n")
        for c, value, ok in case.verdicts:
            sign = "≤" if c.bound == "max" else "≥"
            lines.append(
                f"- {c.metric} = {_cell(value, '{:.4g}')} {sign} {c.limit:g}: "
                f"{'pass' if ok else 'FAIL'} ({c.source})"
            )
        lines.append(_axle_line(case))
        lines.append(_references_line(case))
        if case.metrics.get(FIGURE):
            lines.append(f"\n![{case.name}](figures/{case.name}.png)\n")
    return "\n".join(lines) + "\n"


def _axle_line(case: CaseScore) -> str:
    parts = []
    for stem, label in zip(AXLE_METRICS, ("longest slide", "lock time", "lock slide"), strict=True):
        values = _axle_values(case.metrics, stem)
        if values:
            parts.append(f"{label} " + ", ".join(_cell(v, "{:.2f}") for v in values))
    return "- per axle (0 leading): " + "; ".join(parts) if parts else ""


def _axle_values(row: Mapping[str, Any], stem: str) -> list[Any]:
    values: list[Any] = []
    while f"{stem}_{len(values)}" in row:
        values.append(row[f"{stem}_{len(values)}"])
    return values


STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.5em; text-align: right; }
th { background: #eee; } td.name { text-align: left; font-family: monospace; }
td.pass { background: #d7f5d7; text-align: center; }
td.fail { background: #f8d0d0; text-align: center; }
td.why { text-align: left; font-size: 0.9em; }
details { margin: 0.6em 0; } summary { cursor: pointer; font-family: monospace; }
img { max-width: 100%; border: 1px solid #ccc; }
"""


def page(card: Scorecard, data: Mapping[str, Any]) -> str:
    """One self-contained HTML page: the summary, the table, each case's criteria and figure."""
    esc = html.escape
    head = "".join(
        f"<th>{esc(h)}</th>"
        for h in ("case", "pass", *(h for _, h, _ in COLUMNS), REFERENCE_HEAD, "failed criteria")
    )
    rows = []
    for case in card.cases:
        verdict = '<td class="pass">pass</td>' if case.passed else '<td class="fail">FAIL</td>'
        cells = "".join(f"<td>{_cell(case.metrics.get(m), f)}</td>" for m, _, f in COLUMNS)
        cells += f"<td>{esc(_reference_text(case))}</td>"
        rows.append(
            f'<tr><td class="name"><a href="#{esc(case.name)}">{esc(case.name)}</a></td>'
            f'{verdict}{cells}<td class="why">{esc(_verdict_text(case))}</td></tr>'
        )
    sections = [_case_section(case) for case in card.cases]
    summary = esc(_summary_line(card, data)).replace("**", "")
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>WSP test scorecard: {esc(card.controller.name)}</title>"
        f"<style>{STYLE}</style></head><body>"
        f"<h1>WSP test scorecard: {esc(card.controller.name)}</h1><p>{summary}</p>"
        f"<p>{esc(card.programme.description)}</p>"
        f"<table><tr>{head}</tr>{''.join(rows)}</table>"
        f"<h2>Cases</h2>{''.join(sections)}</body></html>\n"
    )


def _case_section(case: CaseScore) -> str:
    esc = html.escape
    items = "".join(
        f"<li>{esc(c.metric)} = {_cell(v, '{:.4g}')} {'≤' if c.bound == 'max' else '≥'} "
        f"{c.limit:g}: {'pass' if ok else '<b>FAIL</b>'} ({esc(c.source)})</li>"
        for c, v, ok in case.verdicts
    )
    axles = esc(_axle_line(case).removeprefix("- "))
    axles += "<br>" + esc(_references_line(case).removeprefix("- "))
    image = case.metrics.get(FIGURE)
    figure = f'<img alt="{esc(case.name)}" src="data:image/png;base64,{image}">' if image else ""
    return (
        f'<details id="{esc(case.name)}"><summary>{esc(case.name)}: '
        f"{esc(case.description)}</summary><ul>{items}</ul><p>{axles}</p>{figure}</details>"
    )


def scorecard_problem(card: Any) -> str | None:
    """What keeps a JSON document from being a scorecard (None: nothing)."""
    if not isinstance(card, Mapping):
        return "not a mapping"
    for key, kind in (("programme", str), ("controller", str), ("summary", Mapping),
                      ("cases", list)):  # fmt: skip
        if not isinstance(card.get(key), kind):
            return f"no {key} {kind.__name__}"
    summary = card["summary"]
    if not all(isinstance(summary.get(k), int) for k in ("cases", "passed")):
        return "its summary lacks the counts of cases and passes"
    for case in card["cases"]:
        if not (isinstance(case, Mapping) and isinstance(case.get("name"), str)
                and isinstance(case.get("passed"), bool)
                and isinstance(case.get("metrics"), Mapping)):  # fmt: skip
            return "a case without its name, verdict and metrics"
    return None


def _card_line(card: Mapping[str, Any], mixed: bool) -> str:
    summary = card["summary"]
    line = (
        f"- **{card['controller']}**: {summary['passed']} of {summary['cases']} passed, mean "
        f"extension {_cell(summary.get('mean_extension'), '{:+.1f}')} %"
    )
    if mixed:
        line += f", programme {card['programme']} ({card.get('programme_hash') or 'no hash'})"
    return line


def compare(cards: Sequence[Mapping[str, Any]]) -> str:
    """Several scorecards' JSON side by side (Markdown): per case, each controller's verdict
    and extension; each card's programme named where they are not all of one."""
    names = [card["controller"] for card in cards]
    programmes = {(c["programme"], c.get("programme_hash")) for c in cards}
    mixed = len(programmes) > 1
    head = ["case", *(f"{n}: pass, ext. (%)" for n in names)]
    lines = [
        "# WSP test scorecards compared",
        "",
        *(
            ["**Mixed programmes**: these scorecards are of different programmes.", ""]
            if mixed
            else []
        ),
        *(_card_line(c, mixed) for c in cards),
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    by_name = [{case["name"]: case for case in card["cases"]} for card in cards]
    for case in cards[0]["cases"]:
        cells = [case["name"]]
        for table in by_name:
            other = table.get(case["name"])
            if other is None:
                cells.append("–")
                continue
            ext = _cell(other["metrics"].get("stopping_distance_extension"), "{:+.1f}")
            cells.append(f"{'pass' if other['passed'] else '**FAIL**'}, {ext}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
