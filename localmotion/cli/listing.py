"""What `localmotion controllers`, `backends` and `scenarios` print: compact tables that fit an
80-column terminal without cutting a name, and use a wider one to wrap less.

Names and defaults never wrap (their columns are as wide as their longest entry); only the
descriptions wrap, at spaces.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from pydantic import BaseModel
from rich.console import Console, Group, RenderableType
from rich.padding import Padding
from rich.table import Table
from rich.text import Text

from localmotion.config.describe import default_text
from localmotion.errors import install_line
from localmotion.plugins.registry import BackendEntry, Entry
from localmotion.run.catalogue import ScenarioItem

GAP = 2  # columns between two table columns
MIN_DESCRIPTION = 24  # narrowest description column worth having [columns]
INDENT = 4  # indent of a description under its field


def compact_table(headers: Sequence[str], rows: Iterable[Sequence[str]]) -> Table:
    """A borderless table: every column but the last keeps its cells on one line."""
    rows = [list(row) for row in rows]
    table = Table(box=None, pad_edge=False, show_edge=False, padding=(0, GAP, 0, 0), expand=False)
    for k, header in enumerate(headers):
        last = k == len(headers) - 1
        width = max([len(header), *(len(row[k]) for row in rows)])
        table.add_column(
            header,
            style="cyan" if k == 0 else None,
            no_wrap=not last,
            min_width=None if last else width,
            overflow="fold",
            ratio=1 if last else None,
        )
    for row in rows:
        table.add_row(*(Text(cell) for cell in row))
    return table


def fields_table(model: type[BaseModel], width: int) -> RenderableType:
    """A config model's fields (its `type` aside): name, default, description.

    Three columns when the descriptions get room for their longest word at `width`; else each
    description on its own indented lines under its field, so that nothing is cut.
    """
    rows = [
        (name, default_text(name, field), " ".join((field.description or "").split()))
        for name, field in model.model_fields.items()
        if name != "type"
    ]
    if not rows:
        return Text("(no fields)", style="dim")
    name_w = max(len("field"), *(len(r[0]) for r in rows))
    default_w = max(len("default"), *(len(r[1]) for r in rows))
    longest_word = max((len(w) for r in rows for w in r[2].split()), default=0)
    if width - name_w - default_w - 2 * GAP >= max(longest_word, MIN_DESCRIPTION):
        return compact_table(("field", "default", "description"), rows)
    lines: list[RenderableType] = [Text(f"{'field':<{name_w}}  default", style="bold")]
    for name, default, description in rows:
        lines.append(Text.assemble((f"{name:<{name_w}}", "cyan"), "  ", default))
        if description:
            lines.append(Padding(Text(description), (0, 0, 0, INDENT)))
    return Group(*lines)


def entry_block(entry: Entry, width: int) -> RenderableType:
    """One registered controller or backend: its name, summary, plugin and fields."""
    header = Text.assemble((entry.name, "bold"), "  ", (f"(plugin {entry.plugin})", "dim"))
    lines: list[RenderableType] = [header]
    if entry.summary:
        lines.append(Text(entry.summary))
    missing = entry.missing() if isinstance(entry, BackendEntry) else None
    if missing is not None:
        lines.append(Text(f"not usable here: {missing}", style="yellow"))
    lines += [fields_table(entry.config, width), Text("")]
    return Group(*lines)


def show_entries(console: Console, entries: list[Entry], kind: str) -> None:
    """Print every entry, or say that none is installed."""
    if not entries:
        console.print(f"No {kind}s installed.")
    for entry in entries:
        console.print(entry_block(entry, console.width))


def show_scenarios(
    console: Console, named: list[ScenarioItem], files: list[ScenarioItem], entries: list[Entry]
) -> None:
    """The named scenarios, then the files grouped by backend (with the extra each needs)."""
    console.print(Text("Built-in scenarios: localmotion run NAME", style="bold"))
    console.print(compact_table(("name", "backend", "what"), _rows(named, True)))
    by_name = {entry.name: entry for entry in entries}
    for kind in dict.fromkeys(item.backend for item in files):
        entry = by_name.get(kind)
        title = f"\n{kind} scenario files: localmotion run FILE"
        if isinstance(entry, BackendEntry) and entry.extra and entry.missing() is not None:
            title += f" (needs {install_line(entry.extra)})"
        console.print(Text(title, style="bold"))
        chosen = [item for item in files if item.backend == kind]
        console.print(compact_table(("file", "what"), _rows(chosen, False)))


def _rows(items: list[ScenarioItem], with_backend: bool) -> list[tuple[str, ...]]:
    if with_backend:
        return [(item.ref, item.backend, item.description) for item in items]
    return [(item.ref, item.description) for item in items]
