"""MkDocs hooks: reference pages rendered from the code at build time, so they cannot drift.

A page asks for a generated section with an HTML comment marker on a line of its own:

- `<!-- localmotion:config-reference -->`: the `Config` of every controller and the `Scenario`
  of every backend localmotion itself registers (not those of other installed packages), the
  vehicle models, the path shapes and every nested section they use
  (field, type, default, constraints, description), read from the pydantic models.
- `<!-- localmotion:cli-reference -->`: every command of the `localmotion` CLI with its arguments
  and options, read from the typer/click application.
- `<!-- localmotion:log-columns -->`: the columns of `log.csv`, from `LOG_COLUMNS`.
- `<!-- localmotion:extras -->`: the optional extras and what they install, from
  `pyproject.toml`.
- `<!-- localmotion:default-suite -->`: the benchmark `localmotion bench` runs without a file,
  from `localmotion.sweep.spec.default_suite()`.

Formulas are rendered when the site is built: the `\\( … \\)` and `\\[ … \\]` spans that
pymdownx.arithmatex marks become MathML (latex2mathml), which browsers display natively, so a
page needs no script and no network to show them.

The same functions are imported by `tests/docs/test_docs.py`, which checks what they render.
"""

from __future__ import annotations

import enum
import html
import importlib.metadata
import re
import tomllib
import types
from collections.abc import Callable, Iterable
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from localmotion.config.describe import format_value

if TYPE_CHECKING:
    from mkdocs.config.defaults import MkDocsConfig
    from mkdocs.structure.files import Files
    from mkdocs.structure.pages import Page

CONFIG_MARKER = "<!-- localmotion:config-reference -->"
CLI_MARKER = "<!-- localmotion:cli-reference -->"
LOG_MARKER = "<!-- localmotion:log-columns -->"
EXTRAS_MARKER = "<!-- localmotion:extras -->"
SUITE_MARKER = "<!-- localmotion:default-suite -->"
PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"

# What each optional extra is for (links relative to the top of docs/); an extra missing here
# is still listed, with its packages.
EXTRA_PURPOSES: dict[str, str] = {
    "sumo": "the [SUMO backend](backends/sumo.md)",
    "highway": "the [highway-env backend](backends/highway.md) (and MP4 recordings)",
    "video": "MP4 recordings (`--record FILE.mp4`); GIFs need no extra",
    "dask": "running [benchmarks](benchmarks.md#executors) on a Dask cluster",
    "tune": "tuning a controller's parameters with [`localmotion tune`](tuning.md) (Optuna)",
    "dynamics": "the [dynamic vehicle models](vehicles.md) (CommonRoad's single-track models)",
    "docs": "building this site ([About these docs](about-docs.md))",
    "test": "the test suite and the linter",
}

CORE_DISTRIBUTION = "localmotion"

# Units of the suffixes the naming convention uses (docs/architecture.md: units in names).
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_radps", "rad/s"),
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_1pms", "1/(m·s)"),
    ("_1pm", "1/m"),
    ("_rad", "rad"),
    ("_us", "µs"),
    ("_m", "m"),
    ("_s", "s"),
)

# What each log column means; a column without an entry still appears, with its unit.
LOG_COLUMN_NOTES: dict[str, str] = {
    "time_s": "Simulation time of the tick.",
    "x_m": "Vehicle reference point, world x (rear axle for bicycles).",
    "y_m": "Vehicle reference point, world y.",
    "yaw_rad": "Heading, counter-clockwise from world x.",
    "speed_mps": "Signed longitudinal speed.",
    "steer_rad": "Front-wheel angle (bicycle models; 0 otherwise).",
    "yaw_rate_radps": "Yaw rate.",
    "cmd_speed_mps": "Speed the controller commanded this tick.",
    "cmd_curvature_1pm": "Curvature the controller commanded this tick (+ turns left).",
    "progress_m": "Arclength of the closest path point, measured by the runner.",
    "cross_track_m": "Signed distance to the path, + when the vehicle is left of it.",
    "heading_error_rad": (
        "Vehicle yaw minus the direction of the path segment holding the closest point, "
        "wrapped to [-π, π)."
    ),
    "closest_x_m": "Closest path point, world x.",
    "closest_y_m": "Closest path point, world y.",
    "lookahead_x_m": "Point the controller aimed at (NaN if it reports none), world x.",
    "lookahead_y_m": "Point the controller aimed at, world y.",
    "lookahead_m": "Lookahead distance the controller used (NaN if none).",
    "compute_us": "Wall-clock time of the controller's `compute` call.",
    "leader_gap_m": "Free gap from the ego's front to the leader on the path (NaN: none known).",
    "leader_speed_mps": "The leader's speed along the path (NaN: none known).",
    "stop_distance_m": "Ego front to the nearest stop point the backend reported (NaN: none).",
    "stop_reason": "Why it stops there: 0 red light, 1 amber light, 2 yield, 3 crossing "
    "traffic, 4 obstacle, 5 end of path (NaN: none).",
    "speed_limit_mps": "Speed the limits ahead allow here, braked for comfortably (NaN: none).",
    "speed_bound_mps": "The traffic law's bound on the commanded speed; the speed applied is "
    "the smaller of this and `cmd_speed_mps` (NaN: nothing known, or the controller handles "
    "traffic itself).",
    "follower_gap_m": "Free gap from the vehicle behind on the path to the ego's back (NaN: "
    "none known; only backends whose ego can back up report one).",
}


# --------------------------------------------------------------------------- MkDocs entry point


def on_page_markdown(markdown: str, page: Page, config: MkDocsConfig, files: Files) -> str:
    """Replace each marker line with the section it names."""
    renderers: dict[str, Callable[[], str]] = {
        CONFIG_MARKER: render_config_reference,
        CLI_MARKER: render_cli_reference,
        LOG_MARKER: render_log_columns,
        EXTRAS_MARKER: render_extras,
        SUITE_MARKER: render_default_suite,
    }
    for marker, render in renderers.items():
        if marker in markdown:
            markdown = markdown.replace(marker, render())
    return markdown


def on_page_content(html_text: str, page: Page, config: MkDocsConfig, files: Files) -> str:
    """Render the page's formulas to MathML."""
    return render_math(html_text)


# --------------------------------------------------------------------------- formulas

_INLINE_MATH = re.compile(r'<span class="arithmatex">\\\((.*?)\\\)</span>', re.S)
_DISPLAY_MATH = re.compile(r'<div class="arithmatex">\\\[(.*?)\\\]</div>', re.S)


def tex_to_mathml(tex: str, display: bool) -> str:
    """One formula as a MathML element (block-level when `display`)."""
    from latex2mathml.converter import convert

    return convert(tex.strip(), display="block" if display else "inline")


def render_math(html_text: str) -> str:
    """Every arithmatex formula of a rendered page replaced by its MathML."""
    html_text = _DISPLAY_MATH.sub(
        lambda m: f'<div class="math">{tex_to_mathml(html.unescape(m.group(1)), True)}</div>',
        html_text,
    )
    return _INLINE_MATH.sub(lambda m: tex_to_mathml(html.unescape(m.group(1)), False), html_text)


# --------------------------------------------------------------------------- cell formatting


def unit_of(name: str) -> str:
    """The unit a field or column name declares by its suffix, or ''."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return ""


def cell(text: str) -> str:
    """Text safe inside a Markdown table cell; `code spans` are kept as they are."""
    parts = text.replace("\n", " ").split("`")
    for k in range(0, len(parts), 2):  # outside code spans
        plain = html.escape(parts[k], quote=False)
        plain = plain.replace("|", "\\|").replace("*", "\\*").replace("_", "\\_")
        plain = plain.replace("[", "&#91;").replace("]", "&#93;").replace("$", "&#36;")
        parts[k] = plain
    return "`".join(parts)


def code(text: str) -> str:
    """`text` as a code span (backticks inside are doubled around)."""
    return f"`` {text} ``" if "`" in text else f"`{text}`"


def first_paragraph(doc: str | None) -> str:
    """The first paragraph of a docstring, on one line."""
    if not doc:
        return ""
    return " ".join(doc.strip().split("\n\n")[0].split())


CONSTRAINTS: tuple[tuple[str, str], ...] = (
    ("gt", "> "),
    ("ge", "≥ "),
    ("lt", "< "),
    ("le", "≤ "),
    ("multiple_of", "multiple of "),
    ("min_length", "length ≥ "),
    ("max_length", "length ≤ "),
)


def format_constraints(field: FieldInfo) -> str:
    """The field's numeric and length bounds, e.g. '> 0, ≤ 1'."""
    found = []
    for meta in field.metadata:
        for attr, prefix in CONSTRAINTS:
            bound = getattr(meta, attr, None)
            if bound is not None:
                found.append(prefix + format_value(bound))
    return ", ".join(found)


# --------------------------------------------------------------------------- model graph


def model_types(annotation: Any) -> list[type[BaseModel]]:
    """Every pydantic model an annotation mentions (through unions, lists, Annotated…)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in get_args(annotation):
        for model in model_types(arg):
            if model not in found:
                found.append(model)
    return found


def literal_type(model: type[BaseModel]) -> str | None:
    """The single value of the model's `type: Literal[...]` field, if it has one."""
    field = model.model_fields.get("type")
    if field is None or get_origin(field.annotation) is not Literal:
        return None
    args = get_args(field.annotation)
    return str(args[0]) if len(args) == 1 else None


class Catalogue:
    """Models to render, each with a unique anchor, in the order of their sections."""

    def __init__(self) -> None:
        self.anchors: dict[type[BaseModel], str] = {}
        self._used: set[str] = set()

    def add(self, model: type[BaseModel], anchor: str) -> None:
        """Give `model` an anchor unless it already has one."""
        if model in self.anchors:
            return
        base = re.sub(r"[^a-z0-9]+", "-", anchor.lower()).strip("-")
        unique, n = base, 2
        while unique in self._used:
            unique, n = f"{base}-{n}", n + 1
        self._used.add(unique)
        self.anchors[model] = unique

    def nested(self, roots: Iterable[type[BaseModel]]) -> list[type[BaseModel]]:
        """Models reached from `roots` through their fields that have no anchor yet."""
        found: list[type[BaseModel]] = []
        queue = list(roots)
        seen: set[type[BaseModel]] = set(queue)
        while queue:
            model = queue.pop(0)
            for field in model.model_fields.values():
                for inner in model_types(field.annotation):
                    if inner in seen:
                        continue
                    seen.add(inner)
                    queue.append(inner)
                    if inner not in self.anchors:
                        found.append(inner)
        return found

    def link(self, model: type[BaseModel]) -> str:
        """A Markdown link to the model's section."""
        label = literal_type(model) or model.__name__
        return f"[{label}](#{self.anchors[model]})" if model in self.anchors else label


def format_type(annotation: Any, catalogue: Catalogue) -> str:
    """A field's type in words a config author understands; models link to their section."""
    if annotation is type(None):
        return "null"
    if annotation is Any:
        return "any"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return catalogue.link(annotation)
    if isinstance(annotation, type) and issubclass(annotation, PurePath):
        return "file path"
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return " \\| ".join(code(format_value(m.value)) for m in annotation)
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return format_type(args[0], catalogue)
    if origin in (Union, types.UnionType):
        return " \\| ".join(format_type(a, catalogue) for a in args)
    if origin is Literal:
        return " \\| ".join(code(format_value(a)) for a in args)
    if origin is not None:
        name = getattr(origin, "__name__", str(origin))
        if name in {"Sequence", "tuple"} and len(args) == 2 and args[1] is Ellipsis:
            return f"list of {format_type(args[0], catalogue)}"
        if name in {"list", "set", "frozenset", "Sequence"} and len(args) == 1:
            return f"list of {format_type(args[0], catalogue)}"
        inner = ", ".join(format_type(a, catalogue) for a in args)
        return f"[{inner}]" if name == "tuple" else f"{name}[{inner}]"
    if isinstance(annotation, type):
        return {"str": "string", "int": "integer", "bool": "boolean"}.get(
            annotation.__name__, annotation.__name__
        )
    return cell(str(annotation).replace("typing.", ""))


def format_default(name: str, field: FieldInfo, catalogue: Catalogue) -> str:
    """The default, 'required', or for a nested model the section whose defaults apply."""
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        value = field.default_factory()  # type: ignore[call-arg]
        if isinstance(value, BaseModel):
            kind = literal_type(type(value))
            if kind is not None:
                return f"{code('type: ' + kind)} ({catalogue.link(type(value))} defaults)"
            return f"{catalogue.link(type(value))} defaults"
    else:
        value = field.default
    return code(format_value(value, name))


def fields_table(model: type[BaseModel], catalogue: Catalogue) -> str:
    """The model's fields as a Markdown table."""
    rows = [
        "| field | type | default | allowed | description |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, field in model.model_fields.items():
        description = field.description or ""
        if name == "type" and not description:
            description = "Selects this model; write exactly this value."
        unit = unit_of(name)
        unit_note = f" Unit: {unit}." if unit and f"[{unit}]" not in description else ""
        rows.append(
            "| "
            + " | ".join(
                [
                    code(name),
                    format_type(field.annotation, catalogue),
                    format_default(name, field, catalogue),
                    cell(format_constraints(field)),
                    cell(description + unit_note),
                ]
            )
            + " |"
        )
    return "\n".join(rows)


def model_section(model: type[BaseModel], title: str, catalogue: Catalogue, intro: str = "") -> str:
    """A heading with the model's anchor, its docstring, and its fields table."""
    lines = [f"### {title} {{ #{catalogue.anchors[model]} }}", ""]
    text = intro or first_paragraph(model.__doc__)
    if text:
        lines += [text, ""]
    lines += [
        f"Python: {code(model.__module__ + '.' + model.__qualname__)}",
        "",
        fields_table(model, catalogue),
        "",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------- config reference


def entry_point_distributions() -> dict[str, str]:
    """Entry-point name in the `localmotion` group -> the distribution that declares it."""
    found: dict[str, str] = {}
    for ep in importlib.metadata.entry_points(group="localmotion"):
        found[ep.name] = ep.dist.name if ep.dist is not None else "?"
    return found


def config_sections() -> dict[str, list[tuple[str, type[BaseModel], str]]]:
    """Section title -> (heading, model, intro) for everything the reference renders."""
    from localmotion.backends.kinematic.shapes import PathShape
    from localmotion.control import VehicleConfig
    from localmotion.plugins import backends, controllers

    dists = entry_point_distributions()

    def own(plugin: str) -> bool:
        return dists.get(plugin) == CORE_DISTRIBUTION

    def intro(entry: Any) -> str:
        return f"{cell(entry.summary)} (plugin {code(entry.plugin)}.)"

    own_controllers = [(code(e.name), e.config, intro(e)) for e in controllers() if own(e.plugin)]
    scenarios = [(code(e.name), e.config, intro(e)) for e in backends() if own(e.plugin)]
    vehicles = [(code(literal_type(m) or m.__name__), m, "") for m in model_types(VehicleConfig)]
    shapes = [(code(literal_type(m) or m.__name__), m, "") for m in model_types(PathShape)]
    sections = {
        "Controllers": own_controllers,
        "Backend scenarios": scenarios,
        "Vehicle models": vehicles,
        "Path shapes": shapes,
    }
    return {title: items for title, items in sections.items() if items}


ANCHOR_PREFIXES = {
    "Controllers": "controller",
    "Backend scenarios": "scenario",
    "Vehicle models": "vehicle",
    "Path shapes": "path",
}


def render_config_reference() -> str:
    """Every config model the registered plugins use, as Markdown."""
    sections = config_sections()
    catalogue = Catalogue()
    for title, items in sections.items():
        for _, model, _ in items:
            name = literal_type(model) or model.__name__
            catalogue.add(model, f"{ANCHOR_PREFIXES[title]}-{name}")
    nested = catalogue.nested(m for items in sections.values() for _, m, _ in items)
    for model in nested:
        catalogue.add(model, f"section-{model.__name__}")
    out: list[str] = []
    for title, items in sections.items():
        out += [f"## {title}", ""]
        out += [model_section(model, heading, catalogue, intro) for heading, model, intro in items]
    if nested:
        out += [
            "## Nested sections",
            "",
            "Mappings that appear inside the configs above (linked from their type column).",
            "",
        ]
        out += [model_section(m, code(m.__name__), catalogue) for m in nested]
    return "\n".join(out)


def documented_models() -> list[type[BaseModel]]:
    """Every model `render_config_reference` renders (used by the tests)."""
    sections = config_sections()
    roots = [m for items in sections.values() for _, m, _ in items]
    catalogue = Catalogue()
    for model in roots:
        catalogue.add(model, model.__name__)
    return roots + catalogue.nested(roots)


# --------------------------------------------------------------------------- CLI reference
# Typer ships its own copy of click, so commands and parameters are handled by their public
# attributes (`list_commands`, `get_params`, `param_type_name`…) rather than by isinstance.


def cli_root() -> Any:
    """The `localmotion` click command, with every command module registered."""
    import typer

    import localmotion.cli.main  # noqa: F401  (imports and registers every command module)
    from localmotion.cli.app import app

    return typer.main.get_command(app)


def _context(command: Any, name: str, parent: Any = None) -> Any:
    return command.context_class(command, info_name=name, parent=parent)


def cli_commands(command: Any = None, prefix: str = "localmotion") -> list[tuple[str, Any]]:
    """(full name, command) for every command and group under the root, depth first."""
    if command is None:
        command = cli_root()
    found: list[tuple[str, Any]] = []
    if hasattr(command, "list_commands"):
        ctx = _context(command, prefix)
        for name in command.list_commands(ctx):
            sub = command.get_command(ctx, name)
            if sub is None or getattr(sub, "hidden", False):
                continue
            full = f"{prefix} {name}"
            found.append((full, sub))
            found += cli_commands(sub, full)
    return found


def _param_type(param: Any, ctx: Any) -> str:
    display = getattr(param, "display_type", None)
    if callable(display):
        return str(display(ctx)).strip("<>")
    return str(getattr(getattr(param, "type", None), "name", "value"))


def _param_row(param: Any, ctx: Any) -> str:
    is_option = param.param_type_name == "option"
    if is_option:
        names = ", ".join(code(o) for o in [*param.opts, *param.secondary_opts])
    else:
        names = code(param.name.upper())
    kind = "flag" if getattr(param, "is_flag", False) else _param_type(param, ctx)
    if param.multiple:
        if kind.startswith("list[") and kind.endswith("]"):
            kind = kind[5:-1]
        kind += " (repeatable)"
    default = param.default
    if param.required:
        default_text = "**required**"
    elif default is None or default == () or default == [] or callable(default):
        default_text = "—"
    else:
        default_text = code(format_value(default))
    return f"| {names} | {cell(kind)} | {default_text} | {cell(param.help or '')} |"


def render_cli_reference() -> str:
    """Every CLI command with its usage, help and parameters, as Markdown."""
    out: list[str] = []
    for full, command in cli_commands():
        ctx = _context(command, full)
        anchor = "cli-" + "-".join(full.split()[1:])
        usage = " ".join([full, *command.collect_usage_pieces(ctx)])
        out += [f"## `{full}` {{ #{anchor} }}", "", (command.help or "").strip(), ""]
        out += ["```text", usage, "```", ""]
        params = [p for p in command.get_params(ctx) if p.name != "help"]
        if params:
            out += ["| argument / option | type | default | description |"]
            out += ["| --- | --- | --- | --- |"]
            out += [_param_row(p, ctx) for p in params]
            out += [""]
    return "\n".join(out)


# --------------------------------------------------------------------------- log columns


def render_log_columns() -> str:
    """The columns of `log.csv` with their units, as Markdown."""
    from localmotion.run.log import LOG_COLUMNS

    rows = ["| column | unit | meaning |", "| --- | --- | --- |"]
    for name in LOG_COLUMNS:
        rows.append(
            f"| {code(name)} | {unit_of(name) or '—'} | {cell(LOG_COLUMN_NOTES.get(name, ''))} |"
        )
    return "\n".join(rows)


# --------------------------------------------------------------------------- extras


def optional_extras() -> dict[str, list[str]]:
    """Extra name -> its requirement strings, from pyproject.toml."""
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    return dict(project.get("optional-dependencies", {}))


def render_extras() -> str:
    """The optional extras, what they install and what for, as Markdown."""
    rows = ["| extra | installs | for |", "| --- | --- | --- |"]
    for name, requirements in optional_extras().items():
        packages = ", ".join(code(r) for r in requirements)
        rows.append(f"| {code(name)} | {packages} | {EXTRA_PURPOSES.get(name, '')} |")
    return "\n".join(rows)


# --------------------------------------------------------------------------- default suite


def render_default_suite() -> str:
    """The default benchmark as the YAML file it is equivalent to, and its size."""
    import yaml

    from localmotion.sweep.spec import default_plan, default_suite

    plan = default_plan()
    groups: dict[tuple[str, int], int] = {}
    for scenario in plan.episodes.scenarios:
        kind = (str(scenario.config.type), len(scenario.seeds))
        groups[kind] = groups.get(kind, 0) + 1
    parts = [
        f"{count} {backend} scenarios × {seeds} seed{'s' * (seeds > 1)}"
        for (backend, seeds), count in groups.items()
    ]
    text = yaml.safe_dump(default_suite(), sort_keys=False, default_flow_style=None, width=90)
    return "\n".join(
        [
            "```yaml",
            text.rstrip(),
            "```",
            "",
            f"That is {len(plan.controllers)} controllers × ({' + '.join(parts)}) = "
            f"{len(plan.episodes)} episodes, written to `localmotion-out/bench-{plan.name}`. "
            "The SUMO scenarios are the bundled ones (`sumo_scenarios/`, paths relative to the "
            "source tree); without the `sumo` extra they are skipped with a message.",
        ]
    )
