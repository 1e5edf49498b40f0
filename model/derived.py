"""The derived channels: every quantity the model outputs besides its states, in one table.

Each entry is one quantity: its name (with its unit in it, as at every boundary), unit,
the paper's equation, the expression that computes it, and what it is. As PyBaMM keeps
its model's variables, this table is the one place a channel is written:

- the compiled kernel that computes the channels at every output sample
  (model/derived_kernel.py) is generated from it, in the table's order;
- the channel-to-equation table of docs/model.md is generated from it, each channel with
  the component laws it calls and the parameter set's names it reads (model/constants_table.py,
  which writes the table of the kernel's constants `c.` beside it).

`regen channels` (a hidden command) rewrites both; tests/test_model_channels.py fails if
either is out of date.

An expression is numba-compilable Python over the state vector `y`, the absolute
pressures `p` = exp(y[:4]) of its log-pressure states (given to the kernel: for a block,
numpy's vectorised exp computes them for all samples at once, several times faster than
one exp call per pressure and sample, about a sixth of the channels' arithmetic), the excitation's
displacement `x` and velocity `v`, the run's `Constants` `c` (model/system.py), the
component modules (model/components/), the right-hand side's own component calls
(`_valve`, `_refill_valve`, `_motor`, `_hose_drop_on_delivery`, `_beta` of
model/system.py, so that a channel and the right-hand side evaluate the same law) and the quantities above it in the table. Intermediate
quantities (`output=False`) are computed but not output. A `hydraulic` quantity needs the
hydraulic circuit: in the offline set-up (the generator alone at an imposed speed) it is
not computed, and its channel is NaN (0 for a power or a loss: nothing flows).

A row is the quantity's law alone. The generator decides once per chunk of samples, not
per sample, a conditional expression whose test reads the constants alone, and takes two
more branches from the laws' own source (model/law_branches.py): a law's switch (a
parameter it tests against 0, an extension that is off), decided on the constant a row
passes there, and a check valve's shut branch, which a chunk whose samples are all shut
takes in place of the law.

Pressures are gauge (Pa), flows m3/s, powers and losses W (model/energy.py sums them).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

from model import constants_table, law_branches
from model.added_mechanisms import added_mechanisms


@dataclass(frozen=True)
class Quantity:
    """One row of the table."""

    name: str
    unit: str
    equation: str
    """The paper's equation(s) it implements, "Eq 10", "Eqs 8-9", or "" (a definition)."""
    expression: str
    description: str
    offline: str | None = "math.nan"
    """Its value in the offline set-up, where the hydraulics are disconnected: NaN for a
    hydraulic quantity, 0 for a hydraulic power (no flow), None: computed there too."""
    output: bool = True

    @property
    def hydraulic(self) -> bool:
        return self.offline is not None


def _q(name: str, unit: str, equation: str, expression: str, description: str, *,
       offline: str | None = "math.nan", output: bool = True) -> Quantity:
    return Quantity(name, unit, equation, expression, description, offline, output)


def _shaft(name: str, unit: str, equation: str, expression: str, description: str, *,
           output: bool = True) -> Quantity:
    """A quantity of the shaft or the generator, computed in the offline set-up too."""
    return _q(name, unit, equation, expression, description, offline=None, output=output)


def _power(name: str, equation: str, expression: str, description: str) -> Quantity:
    """A hydraulic power or loss (W): 0 in the offline set-up, where nothing flows."""
    return _q(name, "W", equation, expression, description, offline="0.0")


QUANTITIES: tuple[Quantity, ...] = (
    # ---- the shaft and the generator (also in the offline set-up) --------------------
    _shaft("omega", "rad/s", "", "y[Y_OMEGA]", "shaft speed (state)", output=False),
    _shaft("current", "A", "", "y[Y_CURRENT]", "generator current (state)", output=False),
    _shaft("speed_rad_s", "rad/s", "Eq 26", "omega", "shaft speed"),
    _shaft("current_a", "A", "Eq 29", "current", "generator (load) current"),
    _shaft("emf_v", "V", "Eq 28", "generator.emf(omega, c.k_v)", "generator back-EMF"),
    _shaft("voltage_v", "V", "Eq 30", "current * c.r_load if c.load_connected > 0.0 else emf_v",
       "load voltage (the EMF on open circuit)"),
    _shaft("torque_nm", "N*m", "Eq 27", "generator.load_torque(current, c.k_t) + c.c_gen * omega",
       "generator torque on the shaft, with the generator's own drag c_gen"),
    _shaft("power_reg_w", "W", "Eq 31", "current * current * c.r_load if c.load_connected > 0.0 else 0.0",
       "regenerated power, into the load"),
    _shaft("power_captured_w", "W", "Eqs 29-31",
       "current * current * (c.r_in + c.r_load) if c.load_connected > 0.0 else 0.0",
       "electrical power the generator delivers (load and winding)"),
    _shaft("loss_copper_w", "W", "Eq 29", "current * current * c.r_in if c.load_connected > 0.0 else 0.0",
       "winding (copper) loss"),
    _shaft("loss_rectifier_w", "W", "Eq 29",
       "generator.rectifier_drop(current, c.v_d, c.i_d) * current if c.load_connected > 0.0 else 0.0",
       "rectifier forward-drop loss (the `rectifier_drop` extension)"),
    _shaft("loss_conversion_w", "W", "Eqs 27-28", "(c.k_t - c.k_v) * current * omega",
       "mechanical power the k_T/k_V mismatch converts to no electrical power"),
    # ---- the hydraulic circuit -------------------------------------------------------
    _q("p_cap", "Pa", "Eq 10", "p[Y_CAP]", "cap-end chamber, absolute (state)", output=False),
    _q("p_rod", "Pa", "Eq 11", "p[Y_ROD]", "rod-end chamber, absolute (state)", output=False),
    _q("p_line", "Pa", "Eq 16", "p[Y_LINE]", "motor node (hose), absolute (state)", output=False),
    _q("p_acc", "Pa", "Eqs 12-14", "p[Y_ACC]", "accumulator liquid (= gas), absolute (state)",
       output=False),
    _q("q_cap_out_m3_s", "m3/s", "Eq 8", "_valve(p_cap - p_line, c)[0]", "cap-end outlet check valve"),
    _q("q_rod_out_m3_s", "m3/s", "Eq 8", "_valve(p_rod - p_line, c)[0]", "rod-end outlet check valve"),
    _q("q_cap_in_m3_s", "m3/s", "Eq 9", "_refill_valve(c.p_return - p_cap, c)[0]", "cap-end inlet (refill) check valve"),
    _q("q_rod_in_m3_s", "m3/s", "Eq 9", "_refill_valve(c.p_return - p_rod, c)[0]", "rod-end inlet (refill) check valve"),
    _q("delivery_drop", "Pa", "Eq 23", "_hose_drop_on_delivery(q_cap_out_m3_s, q_rod_out_m3_s, c)",
       "hose loss driven by the chambers' delivery (0 in the nominal reading)", output=False),
    _q("motor_state", "", "Eqs 17-23", "_motor(p_line - delivery_drop, omega, c)",
       "(Q_m, dQ_m/dP_line, dQ_m/domega, dp, ...) of the motor and hose", output=False),
    _q("q_m", "m3/s", "Eqs 17-23", "motor_state[0]", "flow through the motor", output=False),
    _q("dp_m", "Pa", "Eqs 20-23", "motor_state[3]", "pressure drop across the motor", output=False),
    _q("hose_drop", "Pa", "Eqs 20-23", "delivery_drop + c.r_p * (1.0 - c.hose_delivery) * q_m",
       "pressure lost in the hose, line to motor inlet", output=False),
    _q("p_cap_pa", "Pa", "Eq 10", "p_cap - c.p_atm", "cap-end chamber pressure"),
    _q("p_rod_pa", "Pa", "Eq 11", "p_rod - c.p_atm", "rod-end chamber pressure"),
    _q("p_acc_pa", "Pa", "Eq 16", "p_line - c.p_atm", "line pressure, measured at the accumulator port"),
    _q("p_motor_pa", "Pa", "Eqs 20-23", "p_line - hose_drop - c.p_atm",
       "motor inlet pressure, the line's less the hose loss"),
    _q("p_gas_pa", "Pa", "Eqs 12-14", "p_acc - c.p_atm", "accumulator gas pressure, behind its port"),
    _q("p_motor_out_pa", "Pa", "Section 5.3", "c.p_return + c.p_b0 + c.r_b * q_m - c.p_atm",
       "motor outlet pressure (P_r in the paper; the `motor_back_pressure` extension adds to it)"),
    _q("force_n", "N", "Eq 6", "cylinder.force(p_cap_pa, p_rod_pa, c.a_cap, c.a_rod)",
       "absorber force, + in compression"),
    _q("torque_motor_nm", "N*m", "Eq 24", "motor.motor_torque(dp_m, c.d_m, c.eta_m)", "motor shaft torque"),
    _q("q_acc_m3_s", "m3/s", "Eq 15", "orifice.orifice_flow(p_line - p_acc, c.acc_gain, c.p_t)[0]",
       "into the accumulator through its port"),
    _q("q_motor_m3_s", "m3/s", "Eqs 17-23", "q_m", "through the motor"),
    _q("q_motor_geometric_m3_s", "m3/s", "Eq 17", "motor.geometric_flow(omega, c.d_m)",
       "the motor's displacement flow D_m omega / (2 pi)"),
    _q("q_leak_m3_s", "m3/s", "Eqs 18-19", "q_m - q_motor_geometric_m3_s", "motor internal leakage"),
    _q("acc_liquid_m3", "m3", "Eqs 12-13", "accumulator.liquid_volume(p_acc, c.v_c, c.p_pc, c.k_gas)",
       "liquid volume in the accumulator"),
    _q("v_cap_m3", "m3", "Eq 4", "cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[0]",
       "cap-end chamber volume"),
    _q("v_rod_m3", "m3", "Eq 5", "cylinder.chamber_volumes(x, c.a_cap, c.a_rod, c.s0, c.v_ic, c.v_ir, c.v_cyd)[1]",
       "rod-end chamber volume"),
    _q("beta_line_pa", "Pa", "Eqs 43-44", "_beta(p_line, c)[0]", "effective bulk modulus in the hose"),
    _power("power_in_w", "Eq 7", "force_n * v", "actuator's input power F v"),
    _power("loss_valves_w", "Eqs 8-9",
       "((p_cap - p_line) * q_cap_out_m3_s + (p_rod - p_line) * q_rod_out_m3_s"
       " + (c.p_return - p_cap) * q_cap_in_m3_s + (c.p_return - p_rod) * q_rod_in_m3_s)",
       "the four check valves: pressure drop times flow"),
    _power("loss_acc_port_w", "Eq 15", "(p_line - p_acc) * q_acc_m3_s", "accumulator port orifice"),
    _power("loss_hose_w", "Eqs 20-23", "hose_drop * q_m", "hose (Hagen-Poiseuille)"),
    _power("loss_leakage_w", "Eqs 18-19", "dp_m * q_leak_m3_s", "motor internal leakage"),
    _power("loss_motor_mech_w", "Eq 24", "(1.0 - c.eta_m) * dp_m * q_motor_geometric_m3_s",
       "motor mechanical loss (1 - eta_m)"),
    _power("loss_back_pressure_w", "Section 5.3", "(c.p_b0 + c.r_b * q_m) * q_m",
       "motor outlet back pressure (the `motor_back_pressure` extension)"),
    _power("power_return_w", "Eqs 9, 17", "(c.p_return - c.p_atm) * (q_m - q_cap_in_m3_s - q_rod_in_m3_s)",
       "power exchanged with the return reservoir at P_r"),
    _power("loss_friction_w", "Eqs 25-26",
       "rotor.friction_torque(omega, c.c_v, c.t_c, c.omega_c, c.c_w)[0] * omega", "shaft friction"),
    *(_power(e.loss_channel, "Eq 26", f"added_kernel.torque_{e.id}(omega, c.added) * omega",
             f"{e.title} (the `{e.id}` mechanism, model/added_mechanisms/{e.id}.py)") for e in added_mechanisms()),
)
"""Every derived quantity, in the order it is computed."""

CHANNELS: tuple[Quantity, ...] = tuple(q for q in QUANTITIES if q.output)
DERIVED_NAMES: tuple[str, ...] = tuple(q.name for q in CHANNELS)
"""The derived channels' names, in the order of the kernel's output rows."""
CHANNEL_BY_NAME: dict[str, Quantity] = {q.name: q for q in CHANNELS}

ROOT = Path(__file__).resolve().parent.parent
KERNEL_PATH = ROOT / "model" / "derived_kernel.py"
DOC_PATH = ROOT / "docs" / "model.md"
DOC_BEGIN = "<!-- channel table: generated by `regen channels` from model/derived.py -->"
DOC_END = "<!-- end of channel table -->"

_KERNEL_HEAD = '''"""Derived channels at every output sample: GENERATED from model/derived.py by
`regen channels`. Do not edit; change the table.

derive_block() computes a block's channels column by column: after one vectorised exp of
the block's pressures, it takes the samples a chunk at a time (CHUNK, so that the chunk's
rows stay in the cache), and each quantity in one loop of its own over the chunk, which
the compiler vectorises (SIMD: several samples per instruction, the branches as selects);
a quantity's inputs are the rows above it in the chunk. derive_sample() computes one
sample's channels in the table's order; derive() runs it over row-major states, the
straightforward pass the block's channels are tested against. Given a WindowSums,
derive_block adds each chunk's samples to the summary's sums right after computing the
chunk, while its rows are in the cache (model/window_sums.py).
"""

import math

import numpy as np

from model import window_sums
from model.compiled import jit, jit_inline
from model.components import {components}
from model.system import (
    MODE_OFFLINE,
    N_PRESSURES,
    N_STATES,
    Y_ACC,
    Y_CAP,
    Y_CURRENT,
    Y_LINE,
    Y_OMEGA,
    Y_ROD,
    Constants,
    _beta,
    _hose_drop_on_delivery,
    _motor,
    _refill_valve,
    _valve,
)

N_CHANNELS = {n}
CHUNK = 1024
"""Samples per chunk of derive_block: its rows, 39 x 8 kB, stay in the L2 cache."""


def derive_block(states: np.ndarray, xs: np.ndarray, vs: np.ndarray, c: Constants, out: np.ndarray,
                 sums: window_sums.WindowSums | None = None) -> None:
    """Every derived channel at sample k (state states[:, k], displacement xs[k],
    velocity vs[k]) into out[:, k], for every k; states channel-major, (N_STATES, n), and
    used up: its log-pressure rows become the pressures, by numpy's vectorised exp in
    place (no new buffer, whose fresh pages would cost more than the exp). With sums
    (sample k at sums.time_s[k]), the summary's sums over its window in the same pass."""
    log_pressures = window_sums.chamber_log_pressures(states, sums)
    np.exp(states[:N_PRESSURES], out=states[:N_PRESSURES])
    _derive_block(states, xs, vs, c, out, *window_sums.kernel_arguments(sums, log_pressures, states, c))


@jit
def derive(ys, xs, vs, c, out) -> None:
    """The same from row-major states ys[k], sample by sample, each pressure by its own
    exp: the straightforward pass, which derive_block is tested against."""
    y = np.empty(N_STATES)
    p = np.empty(N_PRESSURES)
    for k in range(ys.shape[0]):
        for i in range(N_STATES):
            y[i] = ys[k, i]
        for i in range(N_PRESSURES):
            p[i] = math.exp(y[i])
        derive_sample(y, p, xs[k], vs[k], c, out, k)


@jit_inline
def derive_sample(y, p, x, v, c, out, col) -> None:
    """Every derived channel at state y (absolute pressures p = exp(y[:4])), displacement
    x and velocity v into out[:, col]."""'''


def kernel_source() -> str:
    """The source of model/derived_kernel.py, from the table."""
    row = {q.name: i for i, q in enumerate(CHANNELS)}
    head = _KERNEL_HEAD.format(n=len(CHANNELS), components=", ".join(_components_used()))
    if added_mechanisms():  # their loss channels call model/added_kernel.py
        head = head.replace("from model import window_sums", "from model import added_kernel, window_sums", 1)
    lines = [head]

    def emit(q: Quantity) -> None:
        tag = ", ".join(part for part in (q.unit, q.equation) if part)
        lines.append(f"    {q.name} = {q.expression}  # {tag}")
        if q.output:
            lines.append(f"    out[{row[q.name]}, col] = {q.name}")

    for q in QUANTITIES:
        if not q.hydraulic:
            emit(q)
    lines.append("    if c.mode == MODE_OFFLINE:  # the hydraulics are disconnected")
    lines += [f"        out[{row[q.name]}, col] = {q.offline}" for q in CHANNELS if q.hydraulic]
    lines.append("        return")
    for q in QUANTITIES:
        if q.hydraulic:
            emit(q)
    return "\n".join([*lines, "", "", *_block_source()]) + "\n"


def _components_used() -> list[str]:
    """The component modules (model/components/) the table's expressions call."""
    texts = [text for q in QUANTITIES
             for text in (law_branches.switched(q.expression), *(law_branches.shut_branch(q.expression) or ()))]
    names = {node.id for text in texts for node in ast.walk(ast.parse(text)) if isinstance(node, ast.Name)}
    return [module for module in law_branches.COMPONENTS if module in names]


_SAMPLE = "k"
"""The sample a chunk's loop is at, k0 <= k < k1, unsigned: numba tests a signed index
for a negative one (Python's wrap-around), which turns the vectorised loop's contiguous
loads and stores into gathers and scatters."""


class _Columns(ast.NodeTransformer):
    """An expression over one sample's names made one over the block's columns at sample
    k: a state y[Y_.] or pressure p[Y_.] from its row of states (the pressures
    there after derive_block's exp), x and v from xs and vs, a channel from its row of
    out, an intermediate from its chunk-long scratch row, or inlined (see _inlined)."""

    def __init__(self, columns: dict[str, str], inlined: dict[str, ast.expr]) -> None:
        self.columns = columns
        self.inlined = inlined

    def visit_Subscript(self, node: ast.Subscript) -> ast.AST:
        if isinstance(node.value, ast.Name) and node.value.id in ("y", "p"):
            return ast.parse(f"states[{ast.unparse(node.slice)}, {_SAMPLE}]", mode="eval").body
        return self.generic_visit(node)

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if node.id in self.inlined:
            return self.inlined[node.id]
        if node.id in self.columns:
            return ast.parse(self.columns[node.id], mode="eval").body
        return node


def _inlined(q: Quantity) -> bool:
    """An intermediate not kept in a row of its own but written into each use: a state or
    pressure (one load)."""
    body = ast.parse(q.expression, mode="eval").body
    return isinstance(body, ast.Subscript) and isinstance(body.value, ast.Name) and body.value.id in ("y", "p")


def _elements_of_tuples() -> dict[str, list[tuple[int, Quantity]]]:
    """Each intermediate that is a tuple (_motor's (Q_m, ..., dp, ...)) and the quantities
    that are its elements (q_m = motor_state[0]), the only way the table may use a tuple:
    derive_block computes the tuple once per sample, in one loop that fills its elements'
    rows (a use's own call would compute it once per use)."""
    names = {q.name for q in QUANTITIES}
    elements: dict[str, list[tuple[int, Quantity]]] = {}
    for q in QUANTITIES:
        body = ast.parse(q.expression, mode="eval").body
        for node in ast.walk(body):
            if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in names:
                index = node.slice.value if isinstance(node.slice, ast.Constant) else None
                if node is not body or not isinstance(index, int):
                    raise ValueError(f"{q.name}: a tuple's element must be a quantity of its own, name[integer]")
                elements.setdefault(node.value.id, []).append((index, q))
    return elements


def _loops(target: str, expression: str, tag: str, indent: str) -> list[str]:
    """The loop over the chunk that sets target to expression; a conditional expression
    whose test reads the constants alone decided before it, each branch in a loop of its
    own (in one loop the vectoriser would compute both branches for every sample: an
    extension's tanh the paper's model never evaluates, say)."""
    choice = _constant_choice(expression)
    if choice is None:
        return [f"{indent}for k in range(k0, k1):  # {tag}", f"{indent}    {target} = {expression}"]
    test, then, otherwise = choice
    return [f"{indent}if {test}:", *_loops(target, then, tag, indent + "    "),
            f"{indent}else:", *_loops(target, otherwise, tag, indent + "    ")]


def _constant_choice(expression: str) -> tuple[str, str, str] | None:
    """The first conditional expression in expression whose test reads nothing but the
    constants c: its test, and expression with it replaced by its body, by its orelse."""
    nodes = list(ast.walk(ast.parse(expression, mode="eval")))
    at = next((i for i, node in enumerate(nodes) if isinstance(node, ast.IfExp) and _reads_constants_only(node.test)),
              None)
    if at is None:
        return None

    def choosing(branch: str) -> str:
        tree = ast.parse(expression, mode="eval")
        chosen = list(ast.walk(tree))[at]

        class Choose(ast.NodeTransformer):
            def visit(self, node: ast.AST) -> ast.AST:
                return getattr(chosen, branch) if node is chosen else super().visit(node)

        return ast.unparse(Choose().visit(tree))

    return ast.unparse(nodes[at].test), choosing("body"), choosing("orelse")  # type: ignore[attr-defined]


def _reads_constants_only(test: ast.expr) -> bool:
    nodes = list(ast.walk(test))
    return not any(isinstance(node, ast.Subscript | ast.Call) for node in nodes) and all(
        node.id == "c" for node in nodes if isinstance(node, ast.Name))


def _block_source() -> list[str]:
    """_derive_block: the table's quantities in its order, each in one loop per chunk."""
    row = {q.name: i for i, q in enumerate(CHANNELS)}
    columns = {"x": f"xs[{_SAMPLE}]", "v": f"vs[{_SAMPLE}]"}
    inlined: dict[str, ast.expr] = {}
    elements = _elements_of_tuples()
    element_quantities = [e for pairs in elements.values() for _, e in pairs]
    scratch = [q.name for q in QUANTITIES if not q.output and not _inlined(q) and q.name not in elements]
    lines = [
        "@jit",
        "def _derive_block(states, xs, vs, c, out, window_start, time_s, log_p, beta, sums) -> None:",
        '    """derive_block\'s loops, the pressures already in states; each chunk added to the',
        '    sums over the samples from window_start on (window_sums.accumulate) once computed."""',
        *(f"    {name} = np.empty(CHUNK)" for name in scratch),
        "    for start in range(0, states.shape[1], CHUNK):",
        "        k0 = np.uint64(start)",
        "        k1 = np.uint64(min(start + CHUNK, states.shape[1]))",
    ]

    def target(q: Quantity) -> str:
        return f"out[{row[q.name]}, {_SAMPLE}]" if q.output else f"{q.name}[k - k0]"

    def in_columns(expression: str) -> str:
        return ast.unparse(_Columns(columns, inlined).visit(ast.parse(expression, mode="eval")).body)

    def emit(q: Quantity, indent: str) -> None:
        if q in element_quantities:
            return  # an element: its tuple's loop filled its row
        expression = in_columns(law_branches.switched(q.expression))
        if not q.output and _inlined(q):
            inlined[q.name] = ast.parse(f"({expression})", mode="eval").body
            return
        tag = ", ".join(part for part in (q.unit, q.equation) if part)
        if q.name in elements:
            lines.extend([f"{indent}for k in range(k0, k1):  # {q.name}, {tag}", f"{indent}    {q.name} = {expression}",
                          *(f"{indent}    {target(e)} = {q.name}[{i}]" for i, e in elements[q.name])])
            columns.update({e.name: target(e) for _, e in elements[q.name]})
            return
        shut_branch = law_branches.shut_branch(q.expression)
        if shut_branch is None:
            lines.extend(_loops(target(q), expression, f"{q.name}, {tag}", indent))
        else:
            opens, shut = (in_columns(law_branches.switched(part)) for part in shut_branch)
            lines.extend([f"{indent}n_open = 0", f"{indent}for k in range(k0, k1):  # {q.name}: samples open",
                          f"{indent}    n_open += {opens}", f"{indent}if n_open == 0:",
                          *_loops(target(q), shut, f"{q.name}, shut, {tag}", indent + "    "), f"{indent}else:",
                          *_loops(target(q), expression, f"{q.name}, {tag}", indent + "    ")])
        columns[q.name] = target(q)

    for q in QUANTITIES:
        if not q.hydraulic:
            emit(q, "        ")
    lines.append("        if c.mode == MODE_OFFLINE:  # the hydraulics are disconnected")
    lines.append("            for k in range(k0, k1):")
    lines += [f"                out[{row[q.name]}, {_SAMPLE}] = {q.offline}" for q in CHANNELS if q.hydraulic]
    lines += ["    " + _ACCUMULATE, "            continue"]
    for q in QUANTITIES:
        if q.hydraulic:
            emit(q, "        ")
    return [*lines, _ACCUMULATE]


_ACCUMULATE = "        window_sums.accumulate(out, states, vs, c, k0, k1, window_start, time_s, log_p, beta, sums)"


def doc_table() -> str:
    """The channel-to-equation table of docs/model.md, between its markers: each channel's
    expression, the component laws it calls and the parameter set's names it reads
    (through the intermediates and system.py's helpers, constants_table.reads)."""
    intermediates = {q.name: q.expression for q in QUANTITIES if not q.output}
    parameters = {constant.field: constant.parameters for constant in constants_table.constants()}
    parameters["added"] = tuple(p.name for m in added_mechanisms() for p in m.parameters)  # named as in the set
    rows = [DOC_BEGIN, "", "| channel | unit | paper | expression | laws | parameters | what |",
            "|---|---|---|---|---|---|---|"]
    for q in CHANNELS:
        offline = {None: " (also offline)", "0.0": " (0 offline)"}.get(q.offline, "")
        laws, fields = constants_table.reads(q.expression, intermediates)
        names = dict.fromkeys(name for field in fields for name in parameters[field])
        rows.append(f"| `{q.name}` | {q.unit} | {q.equation or '-'} | `{q.expression}` | {_listed(laws)} |"
                    f" {_listed(names)} | {q.description}{offline} |")
    return "\n".join([*rows, "", DOC_END])


def _listed(names) -> str:
    return ", ".join(f"`{name}`" for name in names) or "-"


def doc_with_tables(doc: str) -> str:
    """docs/model.md with its channel table and its table of the constants replaced by
    their present forms."""
    doc = _replaced(doc, DOC_BEGIN, DOC_END, doc_table())
    return _replaced(doc, constants_table.DOC_BEGIN, constants_table.DOC_END, constants_table.doc_table())


def _replaced(doc: str, begin_marker: str, end_marker: str, table: str) -> str:
    head, begin, rest = doc.partition(begin_marker)
    _, end, tail = rest.partition(end_marker)
    if not begin or not end:
        raise ValueError(f"{DOC_PATH} lacks the markers {begin_marker!r} ... {end_marker!r}")
    return head + table + tail


def write_generated() -> list[Path]:
    """Rewrite the generated kernel and the docs' tables from the table and model/system.py."""
    KERNEL_PATH.write_text(kernel_source())
    DOC_PATH.write_text(doc_with_tables(DOC_PATH.read_text()))
    return [KERNEL_PATH, DOC_PATH]
