"""The kernel's constants under the parameter set's names: one table, read from the code.

The compiled right-hand side reads a run's numbers as short fields of
model/system.py's `Constants` (`c.p_cv_in`, `c.r_p`), which `build_constants` computes
from the parameter set (`p_cv_refill_pa`; `sigma_m2_s`, `rho_kg_m3`, `l_hose_m`,
`a_p_m2`) and the run's conditions (`accumulator_l`, `load_ohm`, `drive_speed_rad_s`).
This module reads both from model/system.py's source, without running it: each field's
unit and meaning from its docstring in `Constants` ("unit: what it is"), and the formula
it is computed by from `build_constants`' call of `Constants(...)`, its local names
(`sqrt_2_rho`) written out and `p["name"]` shown as the parameter's name. So the mapping
is written once, where the kernel's inputs are made, and docs/model.md's table of the
constants (`regen channels`, beside the channel table; tests/test_model_channels.py fails
if it is stale) cannot drift from it.

`reads` follows a channel's expression (model/derived.py) through the intermediates it
uses and the right-hand side's helpers it calls (`_valve`: `check_valve.check_valve_flow`
at `c.valve_gain`, `c.p_cv`, ...) to the component laws and the constants it reads: the
channel table's columns "laws" and "parameters", one hop from a channel to its equations
and the parameter set's names.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

from model.law_branches import COMPONENTS

SYSTEM_PATH = Path(__file__).resolve().parent / "system.py"
RUN_CONDITIONS = ("accumulator_l", "load_ohm", "drive_speed_rad_s")
"""build_constants' arguments besides the parameter set: the run's conditions."""
NAMED_AS_SET = ("added",)
"""Fields left out of the table: the added mechanisms' values (model/added_mechanism.py),
whose own fields are the parameter set's names and values, unrenamed."""


@dataclass(frozen=True)
class Constant:
    """One field of Constants."""

    field: str
    unit: str
    formula: str
    """How build_constants computes it, over the parameter set's names and the run's conditions."""
    parameters: tuple[str, ...]
    """The parameter set's names and the run's conditions the formula reads, in its order."""
    meaning: str


def _system_tree() -> ast.Module:
    return ast.parse(SYSTEM_PATH.read_text())


def _definition(tree: ast.Module, name: str) -> ast.FunctionDef | ast.ClassDef:
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef) and node.name == name:
            return node
    raise ValueError(f"{SYSTEM_PATH} defines no {name}")


def _field_docstrings(tree: ast.Module) -> dict[str, str]:
    """Each Constants field's docstring, in the fields' order."""
    body = _definition(tree, "Constants").body
    fields: dict[str, str] = {}
    for node, after in zip(body, [*body[1:], None]):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            doc = after.value.value if isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant) else ""
            fields[node.target.id] = " ".join(str(doc).split())
    return fields


class _ParameterNames(ast.NodeTransformer):
    """p["name"] as the name itself, and build_constants' local names as their values."""

    def __init__(self, local: dict[str, ast.expr]) -> None:
        self.local = local

    def visit_Subscript(self, node: ast.Subscript) -> ast.AST:
        if isinstance(node.value, ast.Name) and node.value.id == "p" and isinstance(node.slice, ast.Constant):
            return ast.Name(str(node.slice.value))
        return self.generic_visit(node)

    def visit_Name(self, node: ast.Name) -> ast.AST:
        return self.visit(self.local[node.id]) if node.id in self.local else node


def _formulas(tree: ast.Module) -> dict[str, ast.expr]:
    """Each field's expression in build_constants' Constants(...) call, its locals substituted."""
    body = _definition(tree, "build_constants").body
    local = {node.targets[0].id: node.value for node in body
             if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name)}
    returned = next(node.value for node in body if isinstance(node, ast.Return))
    if not (isinstance(returned, ast.Call) and isinstance(returned.func, ast.Name) and returned.func.id == "Constants"):
        raise ValueError("build_constants must return Constants(field=..., ...)")
    names = _ParameterNames(local)
    return {str(k.arg): names.visit(k.value) for k in returned.keywords}


def constants() -> tuple[Constant, ...]:
    """The table: every Constants field, in its order, with its unit, formula, the names
    it reads (any name in it but what system.py defines or imports) and meaning. A field
    without a docstring "unit: what it is" or without a formula is an error naming it."""
    tree = _system_tree()
    docs, formulas = _field_docstrings(tree), _formulas(tree)
    if list(docs) != list(formulas):
        raise ValueError(f"Constants' fields and build_constants' keywords differ (or their order): "
                         f"{sorted(set(docs) ^ set(formulas)) or 'the order'}")
    defined = _system_globals(tree)
    table = []
    for field, doc in docs.items():
        if field in NAMED_AS_SET:
            continue
        unit, colon, meaning = doc.partition(": ")
        if not colon or " " in unit:
            raise ValueError(f"Constants.{field}: its docstring must read 'unit: what it is', not {doc!r}")
        formula = formulas[field]
        names = [n.id for n in ast.walk(formula) if isinstance(n, ast.Name) and n.id not in defined]
        table.append(Constant(field, unit, ast.unparse(formula), tuple(dict.fromkeys(names)), meaning))
    return tuple(table)


def _system_globals(tree: ast.Module) -> set[str]:
    """The names system.py defines or imports, and the builtins build_constants calls."""
    names = {"float", "int", "None"}
    for node in tree.body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            names.update((alias.asname or alias.name).split(".")[0] for alias in node.names)
        elif isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(n.id for target in node.targets for n in ast.walk(target) if isinstance(n, ast.Name))
    return names


def reads(expression: str, intermediates: dict[str, str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The component laws ("module.function") and the Constants fields an expression of
    the channel table calls and reads, through the intermediates it uses (name ->
    expression) and system.py's helpers it calls, in the order they are met."""
    tree = _system_tree()
    helpers = {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}
    laws: list[str] = []
    fields: list[str] = []
    pending: list[ast.AST] = [ast.parse(expression, mode="eval")]
    visited: set[str] = set()
    while pending:
        for node in ast.walk(pending.pop(0)):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                if node.value.id == "c":
                    fields.append(node.attr)
                elif node.value.id in COMPONENTS:
                    laws.append(f"{node.value.id}.{node.attr}")
            elif isinstance(node, ast.Name) and node.id not in visited:
                if node.id in intermediates:
                    visited.add(node.id)
                    pending.append(ast.parse(intermediates[node.id], mode="eval"))
                elif node.id in helpers:
                    visited.add(node.id)
                    pending.append(helpers[node.id])
    return tuple(dict.fromkeys(laws)), tuple(dict.fromkeys(fields))


DOC_BEGIN = "<!-- constants table: generated by `regen channels` from model/system.py -->"
DOC_END = "<!-- end of constants table -->"


def doc_table() -> str:
    """docs/model.md's table of the constants, between its markers."""
    rows = [DOC_BEGIN, "", "| constant | unit | from the parameter set | what |", "|---|---|---|---|"]
    for constant in constants():
        rows.append(f"| `c.{constant.field}` | {constant.unit} | `{constant.formula}` | {constant.meaning} |")
    return "\n".join([*rows, "", DOC_END])
