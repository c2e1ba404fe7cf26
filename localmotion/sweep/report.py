"""The benchmark report: `summary.csv`, `summary.md`, the figures and one `report.md`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FilePath

from localmotion.sweep.episodes import Record
from localmotion.sweep.plots import file_slug, plot_metrics, plot_scenario
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.summary import Cell, format_stat, markdown_table, summarize, write_csv


@dataclass(frozen=True)
class Report:
    """The files of a report and the summary they were made from."""

    cells: list[Cell]
    files: dict[str, FilePath]


def _ranking(cells: list[Cell]) -> list[str]:
    lines = ["## Ranking per scenario", "", "By goal rate, then mean RMS cross-track error.", ""]
    for scenario in dict.fromkeys(c.scenario for c in cells):
        ranked = sorted((c for c in cells if c.scenario == scenario), key=lambda c: c.rank)
        order = ", ".join(
            f"{c.rank}. {c.controller} ({format_stat(c.stats['rms_cross_track_m'])} m)"
            for c in ranked
        )
        lines.append(f"- **{scenario}**: {order}")
    return [*lines, ""]


def _failures(records: list[Record]) -> list[str]:
    failed = [r for r in records if r["status"] == "error"]
    if not failed:
        return []
    lines = ["## Failed episodes", ""]
    lines += [
        f"- {r['controller_label']} on {r['scenario_label']}, seed {r['seed']} "
        f"(`{r['key']}`): {r['error']}"
        for r in failed
    ]
    return [*lines, ""]


def write_report(
    plan: BenchmarkPlan, records: list[Record], out_dir: FilePath, plots: bool = True
) -> Report:
    """Summarise `records` (the plan's episodes) and write the report files into `out_dir`."""
    controllers, scenarios = list(plan.controllers), list(plan.scenarios)
    cells = summarize(records, controllers, scenarios)
    files = {"csv": write_csv(cells, out_dir / "summary.csv")}
    table = markdown_table(cells)
    files["summary"] = out_dir / "summary.md"
    files["summary"].write_text(table + "\n")
    figures: list[str] = []
    if plots and records:
        figures_dir = out_dir / "plots"
        figures_dir.mkdir(exist_ok=True)
        files["metrics_plot"] = plot_metrics(
            cells, controllers, scenarios, figures_dir / "metrics.png"
        )
        figures.append(f"![metrics by controller](plots/{files['metrics_plot'].name})")
        for scenario in scenarios:
            png = plot_scenario(
                records, scenario, controllers, figures_dir / f"scenario-{file_slug(scenario)}.png"
            )
            files[f"plot:{scenario}"] = png
            figures.append(f"### {scenario}\n\n![{scenario}](plots/{png.name})")
    failed = sum(1 for r in records if r["status"] == "error")
    lines = [
        f"# Benchmark `{plan.name}`",
        "",
        f"{len(plan.controllers)} controllers x {len(plan.scenarios)} scenarios x "
        f"{len(plan.seeds)} seeds ({', '.join(map(str, plan.seeds))}): "
        f"{len(records)} of {len(plan.episodes)} episodes recorded, {failed} failed. "
        "Raw records: `results.jsonl`; this table as CSV: `summary.csv`.",
        "",
        *[f"- {message}" for message in (*plan.skipped, *plan.notes)],
        *([""] if plan.skipped or plan.notes else []),
        "## Summary",
        "",
        "Mean ± sample standard deviation over seeds; the best per column and scenario is in "
        "bold. Tracking metrics leave out failed episodes; the goal rate counts them. Compute "
        "time per tick depends on the machine.",
        "",
        table,
        *_ranking(cells),
        *_failures(records),
    ]
    if figures:
        lines += ["## Figures", "", *[f"{figure}\n" for figure in figures]]
    files["report"] = out_dir / "report.md"
    files["report"].write_text("\n".join(lines).rstrip() + "\n")
    return Report(cells, files)
