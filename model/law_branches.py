"""What the channel kernel's generator reads from the component laws' own source.

A row of the channel table (model/derived.py) is a quantity's law alone; the generator
takes two branches from the laws it calls, so that the table need not repeat them:

- A switch: a parameter a law tests against 0.0 (`t_c != 0.0` in rotor.friction_torque,
  `v_d != 0.0` in generator's drop, directly or in a function of its module it passes the
  parameter to). Where a row passes the law a constant `c.t_c` there, the generator writes
  the call as `(law(..., c.t_c, ...) if c.t_c != 0.0 else law(..., 0.0, ...))`, which
  derive_block decides once per chunk (an extension that is off then costs nothing: the
  law's branch folds at compile time, where a per-sample select would compute both). A
  helper of system.py that returns one law's call (`_valve`, `_beta`) is written as that
  call where the law has a switch.
- A shut branch: a law whose value, where the test of its one top-level `if` (a call,
  `is_open(dp, p_cv)`) is false, is what it assigned before it (`q = shut_flow(dp,
  g_leak)`), as check_valve.check_valve_flow. A chunk whose samples all fail the test
  takes that value, the same arithmetic, without the open branch's square roots.

Both are read through model/system.py's helpers a row calls (`_valve(dp, c)` is
`check_valve.check_valve_flow(dp, c.valve_gain, c.p_cv, ...)`), their parameters bound
to the row's arguments.
"""

from __future__ import annotations

import ast
import copy
from functools import cache
from pathlib import Path
from typing import cast

MODEL_DIR = Path(__file__).resolve().parent
COMPONENTS = tuple(sorted(path.stem for path in (MODEL_DIR / "components").glob("*.py") if path.stem != "__init__"))
"""The component modules (model/components/), whose functions are the laws."""


@cache
def _functions(module: str) -> dict[str, ast.FunctionDef]:
    """The functions of model/<module>.py, or of model/components/<module>.py."""
    path = MODEL_DIR / "components" / f"{module}.py" if module in COMPONENTS else MODEL_DIR / f"{module}.py"
    return {node.name: node for node in ast.parse(path.read_text()).body if isinstance(node, ast.FunctionDef)}


def _parameters(function: ast.FunctionDef) -> list[str]:
    return [a.arg for a in function.args.args]


def _is_zero_test(node: ast.AST, parameters: list[str]) -> str | None:
    """The parameter a comparison `parameter == 0.0` or `!= 0.0` tests, or None."""
    if (isinstance(node, ast.Compare) and isinstance(node.left, ast.Name) and node.left.id in parameters
            and len(node.ops) == 1 and isinstance(node.ops[0], ast.Eq | ast.NotEq)
            and isinstance(node.comparators[0], ast.Constant) and node.comparators[0].value == 0.0):
        return node.left.id
    return None


@cache
def switches(module: str, name: str) -> frozenset[str]:
    """The parameters of module.name it tests against 0.0, itself or in a function of its
    module it passes them to."""
    functions = _functions(module)
    function = functions[name]
    parameters = _parameters(function)
    found: set[str] = set()
    for node in ast.walk(function):
        tested = _is_zero_test(node, parameters)
        if tested:
            found.add(tested)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in functions \
                and node.func.id != name:
            inner = switches(module, node.func.id)
            found.update(arg.id for arg, p in zip(node.args, _parameters(functions[node.func.id]))
                         if p in inner and isinstance(arg, ast.Name) and arg.id in parameters)
    return frozenset(found)


def _law(call: ast.Call) -> tuple[str, str] | None:
    """(module, function) of a call of a component law, module.function(...)."""
    func = call.func
    if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) and func.value.id in COMPONENTS:
        return func.value.id, func.attr
    return None


def _helper_law(call: ast.Call) -> ast.Call | None:
    """A call of a helper of model/system.py that returns one law's call, as that call
    over the helper's arguments (`_beta(p_line, c)`: `bulk_modulus.effective_read(p_line,
    c.beta_ref, ...)`); None for any other call."""
    if not isinstance(call.func, ast.Name) or call.func.id not in _functions("system"):
        return None
    helper = _functions("system")[call.func.id]
    body = [node for node in helper.body if not (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant))]
    if len(body) != 1 or not isinstance(body[0], ast.Return) or not isinstance(body[0].value, ast.Call) \
            or _law(body[0].value) is None:
        return None
    bound = _bound(body[0].value, dict(zip(_parameters(helper), call.args)))
    return bound if isinstance(bound, ast.Call) else None


class _Switched(ast.NodeTransformer):
    """Each law call with a constant c.X at a switch, as the conditional on c.X != 0.0; a
    helper's call so as its law's where that has a switch there."""

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        through = _helper_law(node)
        if through is not None:
            switched_law = self.visit_Call(through)
            return switched_law if isinstance(switched_law, ast.IfExp) else node
        law = _law(node)
        if law is None:
            return node
        parameters = _parameters(_functions(law[0])[law[1]])
        for i, (arg, parameter) in enumerate(zip(node.args, parameters)):
            if parameter in switches(*law) and isinstance(arg, ast.Attribute) and isinstance(arg.value, ast.Name) \
                    and arg.value.id == "c":
                off = copy.deepcopy(node)
                off.args[i] = ast.Constant(0.0)
                test = ast.Compare(copy.deepcopy(arg), [ast.NotEq()], [ast.Constant(0.0)])
                return ast.IfExp(test, node, cast(ast.expr, self.visit_Call(off)))
        return node


def switched(expression: str) -> str:
    """expression with each switch of the laws it calls decided on the constant passed there."""
    return ast.unparse(_Switched().visit(ast.parse(expression, mode="eval")))


def _bound(expression: ast.expr, names: dict[str, ast.expr]) -> ast.expr:
    class Bind(ast.NodeTransformer):
        def visit_Name(self, node: ast.Name) -> ast.AST:
            return copy.deepcopy(names[node.id]) if node.id in names else node

    return Bind().visit(copy.deepcopy(expression))


def _shut_of(module: str, function: ast.FunctionDef, args: list[ast.expr]) -> tuple[ast.expr, ast.expr] | None:
    """(test, value) of a law called with args: its one top-level `if` test and the value it
    returns where that is false, bound to args; or, for a helper returning one law's call,
    that law's; None if it has none."""
    names = dict(zip(_parameters(function), args))
    body = [node for node in function.body if not (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant))]
    if len(body) == 1 and isinstance(body[0], ast.Return) and isinstance(body[0].value, ast.Call):
        law = _law(body[0].value)
        if law is None:
            return None
        return _shut_of(law[0], _functions(law[0])[law[1]], [_bound(a, names) for a in body[0].value.args])
    guards = [node for node in body if isinstance(node, ast.If)]
    returned = body[-1]
    if len(guards) != 1 or guards[0].orelse or not isinstance(guards[0].test, ast.Call) \
            or not isinstance(returned, ast.Return) or not isinstance(returned.value, ast.Tuple):
        return None
    first = returned.value.elts[0]
    assigned = {node.targets[0].id: node.value for node in body[:body.index(guards[0])]
                if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name)}
    if not isinstance(first, ast.Name) or first.id not in assigned:
        return None
    value = assigned[first.id]
    if any(isinstance(n, ast.Name) and n.id in assigned for n in ast.walk(value)):
        return None
    qualify = _Qualified(module, _functions(module))
    return qualify.visit(_bound(guards[0].test, names)), qualify.visit(_bound(value, names))


class _Qualified(ast.NodeTransformer):
    """A call of a function of module, as module.function."""

    def __init__(self, module: str, functions: dict[str, ast.FunctionDef]) -> None:
        self.module = module
        self.functions = functions

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        if isinstance(node.func, ast.Name) and node.func.id in self.functions:
            node.func = ast.Attribute(ast.Name(self.module), node.func.id)
        return node


def shut_branch(expression: str) -> tuple[str, str] | None:
    """(test, value) of a row `law(...)[0]` or `helper(...)[0]` (a helper of model/system.py)
    whose law has a shut branch: the test its value branches on and the law's value where
    the test is false, over the row's own arguments; None otherwise."""
    body = ast.parse(expression, mode="eval").body
    if not (isinstance(body, ast.Subscript) and isinstance(body.slice, ast.Constant) and body.slice.value == 0
            and isinstance(body.value, ast.Call)):
        return None
    call = body.value
    law = _law(call)
    if law is not None:
        found = _shut_of(law[0], _functions(law[0])[law[1]], list(call.args))
    elif isinstance(call.func, ast.Name) and call.func.id in _functions("system"):
        found = _shut_of("system", _functions("system")[call.func.id], list(call.args))
    else:
        return None
    return None if found is None else (ast.unparse(found[0]), ast.unparse(found[1]))
