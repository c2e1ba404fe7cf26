"""Each built-in law's steering and regulation math is written once: in one plain function,
which the scalar controller calls and the compiled engine compiles as it is. Walked over the
package and the plugins, no other function holds the same formula (the same expression with
other names)."""

from __future__ import annotations

import ast
import copy
import functools
import inspect
import textwrap
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from localmotion_plugins import adaptive_pure_pursuit, stanley

from localmotion.control import pursuit, regulation
from localmotion.geometry import pose

ROOT = Path(__file__).resolve().parents[2]
LAW_MATH: list[Callable[..., object]] = [
    pursuit.scheduled_lookahead_m,
    pose.arc_curvature,
    adaptive_pure_pursuit.adapted_lookahead,
    stanley.stanley_angle,
    stanley.follow,
    regulation.curvature_constraint,
    regulation.approach_constraint,
    regulation.rate_limited,
    regulation.rotation_curvature,
    regulation._scaled,
]
OPERATIONS = 2  # arithmetic operations and calls an expression needs to count as a formula
PART = 4  # operations a part of a law's formula needs to count on its own
IDIOM = 2  # a part found in more functions than this is an idiom (a norm), not the law's


class _Shape(ast.NodeTransformer):
    """Variables and constants blanked (not the functions called, nor float constants): what
    is left is the formula's shape."""

    def visit_Call(self, node: ast.Call) -> ast.AST:
        node.args = [self.visit(arg) for arg in node.args]
        return node

    def visit_Name(self, node: ast.Name) -> ast.AST:
        return ast.Name(id="_", ctx=ast.Load())

    def visit_Subscript(self, node: ast.Subscript) -> ast.AST:
        return ast.Name(id="_", ctx=ast.Load())  # `p[_K]` reads a value as a name does

    def visit_Constant(self, node: ast.Constant) -> ast.AST:
        return ast.Constant(value=node.value if isinstance(node.value, float) else 0)

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        if isinstance(node.value, ast.Name) and node.value.id == "math":
            return node  # math.atan2 stays itself
        return ast.Name(id="_", ctx=ast.Load())


def _operations(node: ast.AST) -> int:
    return sum(isinstance(n, ast.BinOp | ast.UnaryOp | ast.Call) for n in ast.walk(node))


class _Inlined(ast.NodeTransformer):
    """A function's locals assigned once replaced by what they were assigned: a formula
    written over several statements reads as one expression."""

    def __init__(self, function: ast.AST) -> None:
        assigned = Counter(
            target.id
            for node in ast.walk(function)
            if isinstance(node, ast.Assign | ast.AugAssign | ast.AnnAssign)
            for target in ast.walk(node.targets[0] if isinstance(node, ast.Assign) else node.target)
            if isinstance(target, ast.Name)
        )
        self.values = {
            node.targets[0].id: node.value
            for node in ast.walk(function)
            if isinstance(node, ast.Assign)
            and len(node.targets) == 1
            and isinstance(node.targets[0], ast.Name)
            and assigned[node.targets[0].id] == 1
        }

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if not isinstance(node.ctx, ast.Load):
            return node
        value = self.values.pop(node.id, None)  # popped: a value that names itself stays
        if value is None:
            return node
        inlined = self.visit(copy.deepcopy(value))
        self.values[node.id] = value
        return inlined


def _formulas(function: ast.AST) -> Iterator[str]:
    """The shapes of the expressions in `function` of `OPERATIONS` operations or more, its
    locals inlined."""
    tree = _Inlined(function).visit(copy.deepcopy(function))
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp | ast.Call) and _operations(node) >= OPERATIONS:
            yield _shape(node)


def _functions() -> Iterator[tuple[str, ast.FunctionDef]]:
    for folder in (ROOT / "localmotion", ROOT / "plugins"):
        for file in sorted(folder.rglob("*.py")):
            for node in ast.walk(ast.parse(file.read_text())):
                if isinstance(node, ast.FunctionDef):
                    yield f"{file.relative_to(ROOT)}:{node.lineno} {node.name}", node


def _outermost(node: ast.AST) -> Iterator[ast.AST]:
    """The arithmetic expressions and calls in `node` that no other one holds."""
    if isinstance(node, ast.BinOp | ast.Call):
        yield node
        return
    for child in ast.iter_child_nodes(node):
        yield from _outermost(child)


def _law_formulas(function: ast.AST) -> set[str]:
    """The shapes of what a law's function returns, its locals inlined: each whole, and
    each part of `PART` operations or more that is not an idiom."""
    tree = _Inlined(function).visit(copy.deepcopy(function))
    found = set()
    for statement in ast.walk(tree):
        if not (isinstance(statement, ast.Return) and statement.value is not None):
            continue
        for whole in _outermost(statement.value):
            if _operations(whole) >= OPERATIONS:
                found.add(_shape(whole))
            found |= {
                _shape(part)
                for part in ast.walk(whole)
                if isinstance(part, ast.BinOp | ast.Call) and _operations(part) >= PART
            } - _idioms()
    return found


def _shape(node: ast.AST) -> str:
    return ast.dump(_Shape().visit(copy.deepcopy(node)))


@functools.cache
def _idioms() -> frozenset[str]:
    """Formulas found in more than `IDIOM` functions."""
    counts = Counter(f for found in _formulas_by_function().values() for f in found)
    return frozenset(formula for formula, count in counts.items() if count > IDIOM)


@functools.cache
def _formulas_by_function() -> dict[str, frozenset[str]]:
    return {where: frozenset(_formulas(node)) for where, node in _functions()}


@pytest.mark.parametrize("law", LAW_MATH, ids=lambda f: f.__qualname__)
def test_a_law_s_formula_is_written_in_one_function(law: Callable[..., object]) -> None:
    own = _law_formulas(ast.parse(textwrap.dedent(inspect.getsource(law))))
    assert own, f"{law.__qualname__} has no formula"
    file = Path(inspect.getsourcefile(law) or "").relative_to(ROOT)
    here = f"{file}:{inspect.getsourcelines(law)[1]} {law.__name__}"
    elsewhere = [
        where for where, found in _formulas_by_function().items() if where != here and own & found
    ]
    assert not elsewhere, f"{law.__qualname__}'s formula again in: {elsewhere}"
