"""The documentation covers what the code offers, builds cleanly, and its tutorial package works.

- every hook, CLI command and registered controller is documented;
- the generated configuration reference lists every field of every config model;
- the quick start repeats the README's commands exactly;
- `mkdocs build --strict` succeeds (a dead link or anchor, or a page left out of the nav, fails);
- the tutorial's example package is installed, listed and runs;
- the theory page's figure script reproduces the linearised stability result it illustrates.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import inspect
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest
from pydantic import BaseModel

import localmotion.plugins.hookspecs as hookspecs
from localmotion.backends.kinematic.shapes import PathShape
from localmotion.control import VehicleConfig
from localmotion.plugins import backends, controllers

pytestmark = pytest.mark.xdist_group("default-benchmark-and-speed-study")  # pyproject.toml

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
TUTORIAL_PACKAGE = "localmotion-heading"
TUTORIAL_CONTROLLER = "heading_pursuit"
GENERATED_MARKERS = ("<!-- localmotion:",)


def _load(name: str, file: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, file)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def docs_hooks() -> ModuleType:
    """docs/hooks.py, the MkDocs hook that generates the reference sections."""
    return _load("localmotion_docs_hooks", DOCS / "hooks.py")


@pytest.fixture(scope="module")
def written_docs() -> str:
    """The hand-written Markdown of every page (without the generated sections)."""
    pages = sorted(DOCS.rglob("*.md"))
    assert pages, f"no Markdown pages under {DOCS}"
    return "\n".join(page.read_text() for page in pages)


@pytest.fixture(scope="module")
def config_reference(docs_hooks: ModuleType) -> str:
    return docs_hooks.render_config_reference()


def hookspec_names() -> list[str]:
    marker = f"{hookspecs.PROJECT}_spec"
    return [
        name
        for name, obj in inspect.getmembers(hookspecs, inspect.isfunction)
        if getattr(obj, marker, None) is not None
    ]


# --------------------------------------------------------------------------- coverage


def test_hookspecs_are_found() -> None:
    assert "localmotion_register_controllers" in hookspec_names()


@pytest.mark.parametrize("hook", hookspec_names())
def test_every_hook_is_documented(hook: str, written_docs: str) -> None:
    hooks_page = (DOCS / "reference" / "hooks.md").read_text()
    assert f"`{hook}(register)`" in hooks_page, f"{hook} missing from docs/reference/hooks.md"
    assert written_docs.count(hook) >= 2, f"{hook} is documented only in the hook reference"


def test_every_cli_command_is_documented(docs_hooks: ModuleType, written_docs: str) -> None:
    commands = [full for full, _ in docs_hooks.cli_commands()]
    assert "localmotion run" in commands
    generated = docs_hooks.render_cli_reference()
    for full in commands:
        assert f"`{full}`" in generated, f"{full} missing from the generated CLI reference"
    undocumented = [full for full in commands if full not in written_docs]
    assert not undocumented, f"CLI commands no page explains: {undocumented}"


def test_every_cli_option_is_in_the_reference(docs_hooks: ModuleType) -> None:
    generated = docs_hooks.render_cli_reference()
    for full, command in docs_hooks.cli_commands():
        ctx = command.context_class(command, info_name=full)
        for param in command.get_params(ctx):
            if param.param_type_name == "option" and param.name != "help":
                assert f"`{param.opts[0]}`" in generated, f"{full} {param.opts[0]} missing"


def _own(names_of: object) -> list[str]:
    """The registered names whose plugin ships with localmotion itself."""
    dists = {
        ep.name: ep.dist.name if ep.dist else None
        for ep in importlib.metadata.entry_points(group="localmotion")
    }
    return [e.name for e in names_of if dists.get(e.plugin) == "localmotion"]  # type: ignore[attr-defined]


@pytest.mark.parametrize("name", _own(controllers()))
def test_every_controller_is_documented(
    name: str, written_docs: str, config_reference: str
) -> None:
    anchor = "controller-" + re.sub(r"[^a-z0-9]+", "-", name)
    assert f"{{ #{anchor} }}" in config_reference, f"{name} missing from the config reference"
    assert f"`{name}`" in written_docs, f"no page describes the controller {name}"


def test_config_reference_holds_only_the_projects_own_plugins(config_reference: str) -> None:
    others = [n for n in controllers().names() if n not in _own(controllers())]
    others += [n for n in backends().names() if n not in _own(backends())]
    if not others:
        pytest.skip(
            f"no other package's plugin is installed: pip install -e examples/{TUTORIAL_PACKAGE}"
        )
    for name in others:
        assert f"#controller-{name}" not in config_reference and f"`{name}`" not in config_reference
    assert {"pure_pursuit", "stanley"} <= set(_own(controllers()))


def test_table_names_never_break_inside_a_word() -> None:
    """Code spans in tables (field names) wrap at spaces only; the first column never wraps."""
    css = (DOCS / "stylesheets" / "extra.css").read_text()
    assert "stylesheets/extra.css" in (ROOT / "mkdocs.yml").read_text()
    rules = dict(re.findall(r"([^{}]+)\{([^}]*)\}", re.sub(r"/\*.*?\*/", "", css, flags=re.S)))
    rules = {" ".join(k.split()): v for k, v in rules.items()}
    assert "word-break: normal" in rules[".md-typeset table:not([class]) code"]
    assert "overflow-wrap: normal" in rules[".md-typeset table:not([class]) code"]
    assert "white-space: nowrap" in rules[".md-typeset table:not([class]) td:first-child code"]


@pytest.mark.parametrize("name", backends().names())
def test_every_backend_is_documented(name: str, written_docs: str) -> None:
    assert (DOCS / "backends" / f"{name}.md").is_file(), f"no page docs/backends/{name}.md"
    assert f"backends/{name}.md" in (ROOT / "mkdocs.yml").read_text()


def test_every_builtin_scenario_is_documented() -> None:
    from localmotion.backends.kinematic.builtin import BUILTIN_SCENARIO_NAMES

    page = (DOCS / "backends" / "kinematic.md").read_text()
    missing = [name for name in BUILTIN_SCENARIO_NAMES if f"| `{name}` |" not in page]
    assert not missing, f"built-in scenarios missing from docs/backends/kinematic.md: {missing}"


def test_every_bundled_sumo_scenario_is_documented() -> None:
    page = (DOCS / "backends" / "sumo.md").read_text()
    files = sorted((ROOT / "sumo_scenarios").glob("*/*.yaml"))
    missing = [
        f"{f.parent.name}/{f.name}" for f in files if f"{f.parent.name}/{f.name}" not in page
    ]
    assert not missing, f"bundled SUMO scenarios missing from docs/backends/sumo.md: {missing}"


def test_quickstart_names_every_core_dependency() -> None:
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = [re.split(r"[<>=!~\[ ;]", dep, maxsplit=1)[0] for dep in project["dependencies"]]
    sentence = (DOCS / "quickstart.md").read_text().lower()
    missing = [name for name in names if name.lower() not in sentence]
    assert not missing, f"core dependencies the quick start does not name: {missing}"


def test_every_extra_is_explained(docs_hooks: ModuleType) -> None:
    extras = docs_hooks.optional_extras()
    assert "docs" in extras
    missing = [name for name in extras if name not in docs_hooks.EXTRA_PURPOSES]
    assert not missing, f"extras without a purpose in docs/hooks.py EXTRA_PURPOSES: {missing}"
    table = docs_hooks.render_extras()
    for requirement in extras["docs"]:
        assert f"`{requirement}`" in table


# --------------------------------------------------------------------------- config reference


def _sections(markdown: str) -> dict[str, str]:
    """Anchor -> Markdown of each '### ... { #anchor }' section."""
    parts = re.split(r"^### .*\{ #([a-z0-9-]+) \}$", markdown, flags=re.MULTILINE)
    return {parts[k]: parts[k + 1] for k in range(1, len(parts), 2)}


def _union_members(annotation: object) -> list[type[BaseModel]]:
    from typing import get_args

    found: list[type[BaseModel]] = []
    for arg in get_args(annotation):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            found.append(arg)
        else:
            found += _union_members(arg)
    return found


def test_config_reference_covers_every_builtin_model(docs_hooks: ModuleType) -> None:
    documented = set(docs_hooks.documented_models())
    own = set(_own(controllers())) | set(_own(backends()))
    expected = {e.config for e in [*controllers(), *backends()] if e.name in own}
    expected |= set(_union_members(VehicleConfig)) | set(_union_members(PathShape))
    missing = sorted(m.__qualname__ for m in expected - documented)
    assert not missing, f"models missing from the configuration reference: {missing}"
    assert len(_union_members(PathShape)) >= 8  # the shapes, not just one


def test_config_reference_lists_every_field(docs_hooks: ModuleType, config_reference: str) -> None:
    sections = _sections(config_reference)
    models = docs_hooks.documented_models()
    # Each model's section is found by its Python path line, which the hook writes once.
    by_python_path = {
        re.search(r"^Python: `([^`]+)`$", body, flags=re.MULTILINE).group(1): body  # type: ignore[union-attr]
        for body in sections.values()
    }
    assert len(sections) == len(models), "every model gets exactly one section"
    for model in models:
        body = by_python_path.get(f"{model.__module__}.{model.__qualname__}")
        assert body is not None, f"no section for {model.__qualname__}"
        for field_name, field in model.model_fields.items():
            row = re.search(rf"^\| `{re.escape(field_name)}` \|(.*)\|$", body, flags=re.MULTILINE)
            assert row is not None, f"{model.__qualname__}.{field_name} missing"
            if field.description:
                assert docs_hooks.cell(field.description) in row.group(1)


def test_config_reference_shows_defaults_and_constraints(config_reference: str) -> None:
    pure_pursuit = _sections(config_reference)["controller-pure-pursuit"]
    assert re.search(r"^\| `lookahead_m` \| float \| `0.8` \| &gt; 0 \|", pure_pursuit, re.M)
    assert re.search(r"^\| `lookahead_gain_s` \| float \| `0.8` \| ≥ 0 \|", pure_pursuit, re.M)


def test_log_columns_are_all_explained(docs_hooks: ModuleType) -> None:
    from localmotion.run.log import LOG_COLUMNS

    missing = [c for c in LOG_COLUMNS if c not in docs_hooks.LOG_COLUMN_NOTES]
    assert not missing, f"log columns without an explanation in docs/hooks.py: {missing}"


def test_every_metric_is_explained() -> None:
    from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
    from localmotion.interfaces import Status
    from localmotion.plugins import make_controller
    from localmotion.run import run_episode

    config = controllers().get("pure_pursuit").config()
    result = run_episode(KinematicBackend(), KinematicScenario(), make_controller(config))
    outputs = (DOCS / "reference" / "outputs.md").read_text()
    missing = [name for name in result.metrics if f"`{name}`" not in outputs]
    assert not missing, f"metrics not explained in docs/reference/outputs.md: {missing}"
    statuses = [s.value for s in Status if f"`{s.value}`" not in outputs]
    assert not statuses, f"episode statuses not explained: {statuses}"


# --------------------------------------------------------------------------- pages vs code


def test_quickstart_repeats_the_readme_commands() -> None:
    readme = (ROOT / "README.md").read_text()
    first_block = re.search(r"```(?:bash|sh|console)?\n(.*?)```", readme, flags=re.DOTALL)
    if first_block is None:
        pytest.skip("README.md has no command block yet")
    commands = [line.strip() for line in first_block.group(1).splitlines() if line.strip()]
    quickstart = (DOCS / "quickstart.md").read_text()
    for command in commands:
        assert command in quickstart, f"README command not in docs/quickstart.md: {command}"
    assert commands[0] in (DOCS / "index.md").read_text(), "the home page shows another command"


def test_pages_have_config_examples() -> None:
    pages = {page for page, _, _, _ in _config_blocks()}
    assert {"quickstart.md", "tutorial.md", "benchmarks.md"} <= pages


def test_tutorial_matches_the_example_package() -> None:
    example = ROOT / "examples" / TUTORIAL_PACKAGE
    tutorial = (DOCS / "tutorial.md").read_text()
    entry_point = re.search(
        r"^\[project\.entry-points\.localmotion\]\n(\S+ = \"\S+\")$",
        (example / "pyproject.toml").read_text(),
        flags=re.MULTILINE,
    )
    assert entry_point is not None
    assert entry_point.group(1) in tutorial
    source = (example / "localmotion_heading" / "__init__.py").read_text()
    fields = re.findall(r"^        (\w+): [\w\[\]\"]+ = ", source, flags=re.MULTILINE)
    assert "gain" in fields
    for name in fields:
        assert f"        {name}: " in tutorial, f"Config field {name} not shown in the tutorial"


def _names_local_sumo_files(data: dict[str, object]) -> bool:
    """Whether a run file's SUMO scenario names files that are not in the repository."""
    scenario = data.get("scenario")
    if not (isinstance(scenario, dict) and scenario.get("type") == "sumo"):
        return False
    named = [scenario.get(key) for key in ("net_file", "sumocfg")]
    return not all((DOCS / str(f)).is_file() for f in named if f)


def _config_blocks() -> list[tuple[str, int, str, str]]:
    """(page, line, language, text) of every YAML or TOML block in the pages that is a whole
    run file or benchmark file (fragments such as a lone `path:` mapping are left out)."""
    import tomllib

    import yaml

    blocks = []
    for page in sorted(DOCS.rglob("*.md")):
        text = page.read_text()
        for match in re.finditer(r"^```(yaml|toml)\n(.*?)^```", text, flags=re.M | re.S):
            language, body = match.group(1), match.group(2)
            data = tomllib.loads(body) if language == "toml" else yaml.safe_load(body)
            if isinstance(data, dict) and _names_local_sumo_files(data):
                continue  # validated by test_sumo_own_network_recipe_works, with its files
            if isinstance(data, dict) and {"scenario", "controllers"} & set(data):
                line = text[: match.start()].count("\n") + 1
                blocks.append((str(page.relative_to(DOCS)), line, language, body))
    return blocks


@pytest.mark.parametrize(
    ("page", "line", "language", "text"),
    _config_blocks(),
    ids=[f"{page}:{line}" for page, line, _, _ in _config_blocks()],
)
def test_config_examples_in_the_pages_validate(
    page: str, line: int, language: str, text: str
) -> None:
    import tomllib

    import yaml

    from localmotion.config.loading import load_run
    from localmotion.sweep.spec import resolve_benchmark

    data = tomllib.loads(text) if language == "toml" else yaml.safe_load(text)
    if "controllers" in data:
        plan = resolve_benchmark(data, DOCS, "example")
        assert plan.episodes
        return
    load_run(data, DOCS)


def test_sumo_own_network_recipe_works(tmp_path: Path) -> None:
    """The 'Bringing your own network' files of docs/backends/sumo.md, run in a copy."""
    if importlib.util.find_spec("sumo") is None or importlib.util.find_spec("libsumo") is None:
        pytest.skip("the sumo extra is not installed: pip install -e '.[sumo]'")
    page = (DOCS / "backends" / "sumo.md").read_text()
    recipe = page[page.index("## Bringing your own network") :]
    town = ROOT / "examples" / "town"
    assert (town / "make_town.sh").read_text() in recipe
    assert (town / "town.yaml").read_text() in recipe
    work = tmp_path / "town"
    work.mkdir()
    for name in ("make_town.sh", "town.yaml"):
        shutil.copy(town / name, work / name)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    made = subprocess.run(
        ["bash", str(work / "make_town.sh")], env=env, capture_output=True, text=True, timeout=120
    )
    assert made.returncode == 0, made.stderr
    ran = subprocess.run(
        [*_localmotion_command(), "run", "town/town.yaml", "-o", "out", "--no-plot"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ran.returncode == 0, ran.stdout + ran.stderr
    record = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert record["backend"] == "sumo"
    assert record["metrics"]["completion"] > 0.5


def test_benchmark_example_expands_as_described() -> None:
    import yaml

    from localmotion.sweep.spec import resolve_benchmark

    page = (DOCS / "benchmarks.md").read_text()
    block = re.search(r"```yaml\n(name: lookahead-study.*?)```", page, flags=re.S)
    assert block is not None
    plan = resolve_benchmark(yaml.safe_load(block.group(1)), DOCS, "example")
    if plan.skipped:
        pytest.skip(f"an optional backend is missing: {plan.skipped[0]}")
    assert "pp-fixed(lookahead_m=0.5, target_speed_mps=1)" in plan.controllers
    assert f"= {len(plan.episodes)} episodes" in page
    assert f"{len(plan.controllers)} controllers ×" in page


def test_figures_referenced_by_the_pages_exist(written_docs: str) -> None:
    images = re.findall(r"\]\((img/[^)]+\.png)\)", written_docs)
    assert "img/stability.png" in images
    for image in images:
        assert (DOCS / image).is_file(), f"{image} is referenced but missing"


# --------------------------------------------------------------------------- the build


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:  # the parent package of a dotted name is missing
            found = False
        if not found:
            pytest.skip(
                f"{module} is not installed; install the docs extra: pip install -e '.[docs]'"
            )
    site = tmp_path / "site"
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        timeout=120,
    )
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stdout}\n{done.stderr}"
    configuration = (site / "reference" / "configuration" / "index.html").read_text()
    assert 'id="controller-pure-pursuit"' in configuration  # the hook ran
    assert "localmotion:config-reference" not in configuration
    cli = (site / "reference" / "cli" / "index.html").read_text()
    assert 'id="cli-run"' in cli
    api = (site / "reference" / "api" / "geometry" / "index.html").read_text()
    assert 'id="localmotion.geometry.Path"' in api  # mkdocstrings rendered the docstrings
    theory = (site / "theory" / "index.html").read_text()
    assert theory.count("<math") > 50, "the theory page's formulas were not rendered to MathML"
    assert 'class="arithmatex"' not in theory and "\\(" not in theory  # no raw TeX left
    for page in site.rglob("*.html"):  # nothing is fetched from the network to show a page
        text = page.read_text()
        remote = re.findall(r'<(?:script|link|img)\b[^>]*(?:src|href)="(?:https?:)?//[^"]*"', text)
        assert not remote, f"{page.relative_to(site)} loads {remote[0]}"


# --------------------------------------------------------------------------- tutorial package


def _tutorial_installed() -> None:
    try:
        importlib.metadata.distribution(TUTORIAL_PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        message = (
            f"the tutorial package is not installed: pip install -e examples/{TUTORIAL_PACKAGE}"
        )
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


def _localmotion_command() -> list[str]:
    script = Path(sys.executable).with_name("localmotion")
    found = str(script) if script.is_file() else shutil.which("localmotion")
    return [found] if found else [sys.executable, "-m", "localmotion"]


def test_tutorial_package_is_listed_and_runs(tmp_path: Path) -> None:
    _tutorial_installed()
    env = {k: v for k, v in os.environ.items() if k != "LOCALMOTION_BLOCK_PLUGINS"}
    env["COLUMNS"] = "120"  # rich wraps at the terminal width; keep the tutorial's lines whole
    listed = subprocess.run(
        [*_localmotion_command(), "controllers"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert listed.returncode == 0, listed.stderr
    assert TUTORIAL_CONTROLLER in listed.stdout
    assert "plugin heading" in listed.stdout
    tutorial = (DOCS / "tutorial.md").read_text()
    shown = re.search(r"```text\n(heading_pursuit  \(plugin heading\).*?)```", tutorial, re.S)
    assert shown is not None, "the tutorial no longer shows the `localmotion controllers` output"
    printed = {line.rstrip() for line in listed.stdout.splitlines()}
    for line in shown.group(1).splitlines():
        assert line.rstrip() in printed, f"tutorial shows a line the CLI does not print: {line}"
    out = tmp_path / "run"
    ran = subprocess.run(
        [
            *_localmotion_command(),
            "run",
            "straight",
            "--controller",
            TUTORIAL_CONTROLLER,
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert (out / "plot.png").stat().st_size > 0
    record = json.loads((out / "metrics.json").read_text())
    assert record["controller"]["type"] == TUTORIAL_CONTROLLER
    assert record["metrics"]["status"] == "goal"


def test_tutorial_package_passes_the_conformance_check() -> None:
    _tutorial_installed()
    from localmotion.testing import check_controller

    check_controller(TUTORIAL_CONTROLLER)


# --------------------------------------------------------------------------- the theory figure


@pytest.fixture(scope="module")
def figure_numbers(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, float]]:
    """Run docs/figures/make_figures.py into a temporary folder; its figures and numbers."""
    script = _load("localmotion_docs_figures", DOCS / "figures" / "make_figures.py")
    out = tmp_path_factory.mktemp("figures")
    return out, script.make_figures(out)


def test_figure_script_writes_every_figure(
    figure_numbers: tuple[Path, dict[str, float]], written_docs: str
) -> None:
    out, _ = figure_numbers
    written = sorted(f.name for f in out.glob("*.png"))
    assert written == sorted(f.name for f in (DOCS / "img").glob("*.png"))
    for name in written:
        assert (out / name).stat().st_size > 10_000, name
        assert f"img/{name}" in written_docs, f"{name} is produced but no page shows it"


def test_theory_numbers_match_the_figures(figure_numbers: tuple[Path, dict[str, float]]) -> None:
    _, n = figure_numbers
    theory = (DOCS / "theory.md").read_text()
    # "The largest difference ... is 2.7 mm, 1.4 % of the initial offset."
    assert f"{n['stability_worst_gap_m'] * 1000:.1f} mm" in theory
    assert n["stability_worst_gap_m"] < 0.02 * 0.2
    # The two lookahead points of the same pose.
    for name in ("pure_pursuit", "pure_pursuit_circle"):
        assert f"{n[f'{name}_curvature_1pm']:.3f}" in theory, name
    # Tuning: ~0.001 m at 0.8 m, ~0.16 m at 4 m, almost a hundredfold from 0.6 m to 3 m, and
    # the rate-limited vehicle loses the path at 0.4 m and below.
    assert 0.0005 < n["ideal_rms_at_0.8_m"] < 0.002
    assert 0.13 < n["ideal_rms_at_4.0_m"] < 0.2
    assert 50 < n["ideal_rms_at_3.0_m"] / n["ideal_rms_at_0.6_m"] < 100
    assert n["ideal_longest_failing_m"] == 0.0
    assert n["rate_limited_longest_failing_m"] == pytest.approx(0.4)
    assert n["rate_limited_rms_at_0.3_m"] > 0.1 > 0.01 > n["rate_limited_rms_at_0.5_m"]


def test_controller_page_numbers_match_the_figure(
    figure_numbers: tuple[Path, dict[str, float]],
) -> None:
    _, n = figure_numbers
    names = {key.removesuffix("_reached_goal") for key in n if key.endswith("_reached_goal")}
    assert {"pure_pursuit", "stanley"} <= names
    assert all(n[f"{name}_reached_goal"] == 1.0 for name in names)
    for name in ("pure_pursuit", "pure_pursuit_circle", "regulated_pure_pursuit"):
        assert 0.13 < n[f"{name}_inside_m"] < 0.2, name  # "about 0.16 m to the inside"
        assert -0.2 < n[f"{name}_outside_m"] < -0.14, name  # "0.17 m to the outside"
    adaptive = max(n["adaptive_pure_pursuit_inside_m"], -n["adaptive_pure_pursuit_outside_m"])
    assert adaptive < 0.08  # "stays within about 0.07 m"
    assert max(n["stanley_inside_m"], -n["stanley_outside_m"]) < 0.015  # "within 1.5 cm"
    for side in ("inside", "outside"):  # "steers exactly like pure_pursuit here"
        same = n[f"regulated_pure_pursuit_{side}_m"] - n[f"pure_pursuit_{side}_m"]
        assert abs(same) < 1e-3


def test_quickstart_benchmark_matches_the_figure_run(
    figure_numbers: tuple[Path, dict[str, float]],
) -> None:
    _, n = figure_numbers
    quickstart = (DOCS / "quickstart.md").read_text()
    episodes, failed = int(n["bench_episodes"]), int(n["bench_failed"])
    assert f"{episodes} episodes run, 0 reused, {failed} failed" in quickstart
    assert f'("{episodes} reused")' in quickstart
    assert n["bench_goal"] == n["bench_episodes"]  # "All controllers reach the goal"


def test_quickstart_numbers_match_a_fresh_run() -> None:
    from localmotion.backends.kinematic.builtin import builtin_scenario
    from localmotion.config.loading import load_run
    from localmotion.plugins import make_backend, make_controller
    from localmotion.run import run_episode
    from localmotion.sweep.summary import COLUMNS, episode_value, format_value

    config = load_run({"scenario": builtin_scenario("lesson")})
    result = run_episode(
        make_backend(config.scenario.type), config.scenario, make_controller(config.controller)
    )
    quickstart = (DOCS / "quickstart.md").read_text()
    record = {"status": result.status.value, "metrics": result.metrics, "timing": {}}
    assert re.search(rf"│ status +│ +{result.status.value} │", quickstart)
    for column in COLUMNS:
        if column.name in ("goal_rate", "compute_us_per_tick"):
            continue  # not a row / machine-dependent
        shown = format_value(episode_value(record, column.name))
        row = rf"│ {re.escape(column.title)} +│ +{re.escape(shown)} │"
        assert re.search(row, quickstart), (column.title, shown)
