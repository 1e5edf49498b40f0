"""A mechanism added in one file (model/added_mechanism.py, issue 24).

The slow test copies this checkout, writes one file (model/added_mechanisms/bearing_drag.py:
a bearing drag k omega^3, a toy), runs `regen channels` there, and checks in that copy, as
separate processes, that the mechanism is in the parameter set, the simulation, its Jacobian
slopes, the energy audit and `regen simulate --json`, the diagnosis's library and rotor
balance, and the rig variants; and that `regen diagnose` names it, with its value, in the
JSON of an archive recorded on a rig that hides it. Nothing else of the copy is edited.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from model.added_mechanism import KERNEL_PATH
from model.added_mechanisms import kernel

ROOT = Path(__file__).resolve().parent.parent

TOY = '''"""A bearing drag growing with the cube of the speed: a toy added mechanism."""

from model.added_mechanism import AddedMechanism, AddedParameter
from model.compiled import jit


@jit
def torque(omega, k):
    """k omega^3 (N m), its d/domega and d/dk."""
    return k * omega ** 3, 3.0 * k * omega * omega, omega ** 3


MECHANISM = AddedMechanism(
    id="bearing_drag",
    title="cubic bearing drag",
    origin="a toy for tests/test_added_mechanism.py",
    term="-k omega^3",
    parameters=(AddedParameter("bearing_drag_nm_s3_rad3", "N*m*s3/rad3", "cubic drag coefficient k", upper=1.0e-5,
                               initial=1.0e-7, scale=1.0e-7, variant=(0.0, 2.0e-7), present=(1.0e-7, 2.0e-7)),),
    torque=torque,
)
'''

CHECKS = '''
import json, sys
import numpy as np
import model
assert model.__file__.startswith(sys.argv[1]), model.__file__  # the copy's, not the checkout's
from daq.sim.variants import VARIANT_RANGES, draw_mechanisms, draw_variant
from model import Experiment, Sine, load_parameters, simulate
from model.comparison.measured_run import MeasuredRun
from model.diagnosis.balances import TERMS, balance_data
from model.energy import LOSS_CHANNELS
from model.mechanisms import MECHANISM_BY_ID
from model.sensitivity import has_slopes
from model.system import N_SENSITIVE, N_STATES, SENSITIVE, Y_OMEGA, build_constants, evaluate, with_constant

K = "bearing_drag_nm_s3_rad3"
nominal = load_parameters()
out = {"neutral": nominal[K], "unit": nominal.parameters[K].unit}
drag = nominal.with_values({K: 1.0e-7})
exp = Experiment("sine", Sine(1.0, 0.025), 20.0, 0.32, 3.0)
with_drag, without = simulate(drag, exp, 2000.0), simulate(nominal, exp, 2000.0)
out["speed_drop"] = float(np.mean(without.channels["speed_rad_s"]) - np.mean(with_drag.channels["speed_rad_s"]))
audit = with_drag.summary()["energy_audit"]
out["loss_j"] = audit["losses"]["loss_bearing_drag_j"]
out["residual_share"] = abs(audit["energy_balance_error"])
out["audited"] = "loss_bearing_drag_w" in LOSS_CHANNELS
out["slopes"] = has_slopes(drag, K, 1.0e-7, 0.32, 20.0)
c = build_constants(drag, 0.32, 20.0)
y = np.array([*np.log([30e5, 2e5, 29e5, 29e5]), 90.0, 3.0])
f, fc = np.empty(N_STATES), np.empty((N_SENSITIVE, N_STATES))
evaluate(y, 0.01, 0.1, 0.0, c, f, np.empty((N_STATES, N_STATES)), np.empty(N_STATES), fc)
name, h = "added." + K, 1e-13
up, down = np.empty(N_STATES), np.empty(N_STATES)
evaluate(y, 0.01, 0.1, 0.0, with_constant(c, name, 1e-7 + h), up, None, None)
evaluate(y, 0.01, 0.1, 0.0, with_constant(c, name, 1e-7 - h), down, None, None)
out["rate_slope"] = [float(fc[SENSITIVE.index(name), Y_OMEGA]), float((up - down)[Y_OMEGA] / (2 * h))]
m = MECHANISM_BY_ID["bearing_drag"]
out["library"] = [m.balance, list(m.signatures["rotor"]), [p.name for p in m.parameters]]
out["term"] = "bearing_drag" in {t.name for t in TERMS["rotor"]}
keep = with_drag.time_s >= 1.0
run = MeasuredRun("toy", "sine", with_drag.time_s[keep] - 1.0,
                  {c: with_drag.channels[c][keep] for c in ("displacement_m", "p_acc_pa", "p_motor_pa", "speed_rad_s",
                                                            "current_a", "p_cap_pa", "p_rod_pa")},
                  2000.0, 20.0, 0.32, 1.0, 0.025)
rotor = {b.balance: b for b in balance_data(run, nominal)}["rotor"]
column = rotor.terms["bearing_drag"]
coefficient = float(column @ rotor.residual / (column @ column))
out["balance_coefficient"] = coefficient  # the nominal model's balance leaves the drag, k omega^3
out["variant"] = [VARIANT_RANGES[K].mechanism, draw_variant(3)[K], draw_mechanisms(3, ["bearing_drag"])[K]]
print(json.dumps(out))
'''


RECORD = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from tests.diagnose_rig import record_direct
record_direct(Path(sys.argv[2]), hidden={"bearing_drag_nm_s3_rad3": float(sys.argv[3])}, seed=3)
"""


def test_the_added_mechanisms_kernel_is_up_to_date():
    assert KERNEL_PATH.read_text() == kernel(), "model/added_mechanisms/ changed: run `regen channels`"


@pytest.mark.slow
def test_a_mechanism_added_in_one_file_reaches_every_part(tmp_path):
    copy = tmp_path / "regen"
    tracked = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    for name in tracked:
        if (ROOT / name).is_file():
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, copy / name)
    (copy / "model" / "added_mechanisms" / "bearing_drag.py").write_text(TOY)
    env = {**os.environ, "PYTHONPATH": str(copy)}
    env.pop("NUMBA_CACHE_DIR", None)

    def run(*args: str) -> str:
        done = subprocess.run([sys.executable, *args], cwd=copy, env=env, capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, done.stderr[-3000:]
        return done.stdout

    run("-m", "campaign.cli", "channels")
    assert "torque_bearing_drag" in (copy / "model" / "added_kernel.py").read_text()
    assert "`loss_bearing_drag_w`" in (copy / "docs" / "model.md").read_text()
    got = json.loads(run("-c", CHECKS, str(copy)))
    assert got["neutral"] == 0.0 and got["unit"] == "N*m*s3/rad3"
    assert got["speed_drop"] > 0.1  # 0.1 N m of drag at 100 rad/s
    assert got["loss_j"] > 1.0 and got["audited"] and got["residual_share"] < 1e-3
    assert got["slopes"]
    analytic, differences = got["rate_slope"]
    assert analytic < 0.0 and analytic == pytest.approx(differences, rel=1e-6)
    assert got["library"] == ["rotor", ["bearing_drag"], ["bearing_drag_nm_s3_rad3"]] and got["term"]
    assert got["balance_coefficient"] == pytest.approx(1.0e-7, rel=0.05)
    mechanism, drawn, present = got["variant"]
    assert mechanism == "bearing_drag" and 0.0 <= drawn <= 2.0e-7 and 1.0e-7 <= present <= 2.0e-7
    summary = json.loads(run("-m", "campaign.cli", "simulate", "--duration-s", "3", "--sample-rate-hz", "2000",
                             "--set", "bearing_drag_nm_s3_rad3=1e-7", "--json", "-"))
    assert summary["energy_audit"]["losses"]["loss_bearing_drag_j"] > 1.0
    run("-c", RECORD, str(copy), str(tmp_path / "archive"), "1.5e-7")  # six runs of a rig with the drag hidden
    run("-m", "campaign.cli", "diagnose", str(tmp_path / "archive"), "--json", str(tmp_path / "d.json"),
        "--workers", "1", "--max-causes", "1", "--no-identify")
    diagnosis = json.loads((tmp_path / "d.json").read_text())
    [finding] = diagnosis["findings"]
    assert finding["cause"] == "bearing_drag"
    assert finding["parameters"]["bearing_drag_nm_s3_rad3"] == pytest.approx(1.5e-7, rel=0.1)
