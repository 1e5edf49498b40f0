"""Campaign files: what an engineer writes on the whiteboard, as TOML, checked before use.

A campaign has a name and description, the rig and CAN bus it runs on, the sample rate,
how long each hydraulic run records at rest before its motion (``rest_s``), how long each
run settles and records (in excitation cycles or seconds), how often each
run repeats, the rig's limits (Table 1 of Wang et al. 2016 by default) and any number of
blocks. A block is one of

- ``sweep``: excitations × load_ohm × accumulator_l, the generator into the load bank;
- ``open_circuit``: excitations × accumulator_l, no load (Section 4.1, viscous friction);
- ``offline_generator``: drive_speed_rpm × load_ohm, the generator alone on a drive
  motor (Section 4.1, Figs 7-8).

Durations, repetitions and the sample rate set at the top apply to every block unless
the block sets its own. ``load_campaign`` returns a validated :class:`Campaign` or raises
:class:`CampaignError` naming the field and the fix.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from campaign.planning import fields
from campaign.planning.fields import CampaignError
from daq.bus import BusConfig
from daq.hal import SENSOR_RATE_RANGE_HZ, RigLimits
from daq.plausibility import unit_slip

__all__ = [
    "Block",
    "BusConfig",
    "Campaign",
    "CampaignError",
    "Excitation",
    "RigLimits",
    "OfflineGeneratorBlock",
    "OpenCircuitBlock",
    "RigConfig",
    "Span",
    "SweepBlock",
    "Timing",
    "load_campaign",
    "parse_campaign",
]

PAPER_ACCUMULATORS_L = (0.16, 0.32, 0.50, 0.75)
"""The accumulator capacities of Table 2."""


@dataclass(frozen=True)
class Excitation:
    """A sinusoidal piston displacement about mid-stroke (Eqs 1-3)."""

    frequency_hz: float
    amplitude_m: float


@dataclass(frozen=True)
class Span:
    """A duration as the engineer wrote it: so many excitation cycles, or seconds."""

    value: float
    unit: Literal["cycles", "s"]

    def seconds(self, frequency_hz: float | None) -> float:
        if self.unit == "s":
            return self.value
        if frequency_hz is None:
            raise ValueError("a duration in cycles needs an excitation frequency")
        return self.value / frequency_hz


@dataclass(frozen=True)
class Timing:
    settle: Span
    record: Span
    repetitions: int
    rest_s: float = 0.0
    """Seconds recorded at rest before the motion (hydraulic runs; 0: none)."""


@dataclass(frozen=True)
class SweepBlock:
    name: str
    description: str
    excitations: tuple[Excitation, ...]
    load_ohm: tuple[float, ...]
    accumulator_l: tuple[float, ...]
    timing: Timing
    kind: Literal["sweep"] = "sweep"
    why: str = ""
    """Why the block is there (a proposed run's note from `regen diagnose --propose`)."""


@dataclass(frozen=True)
class OpenCircuitBlock:
    name: str
    description: str
    excitations: tuple[Excitation, ...]
    accumulator_l: tuple[float, ...]
    timing: Timing
    kind: Literal["open_circuit"] = "open_circuit"
    why: str = ""
    """Why the block is there (a proposed run's note from `regen diagnose --propose`)."""


@dataclass(frozen=True)
class OfflineGeneratorBlock:
    name: str
    description: str
    drive_speed_rpm: tuple[float, ...]
    load_ohm: tuple[float, ...]
    timing: Timing
    kind: Literal["offline_generator"] = "offline_generator"
    why: str = ""
    """Why the block is there (a proposed run's note from `regen diagnose --propose`)."""


Block = SweepBlock | OpenCircuitBlock | OfflineGeneratorBlock


@dataclass(frozen=True)
class RigConfig:
    name: str = "regen rig"
    accumulators_l: tuple[float, ...] = PAPER_ACCUMULATORS_L
    """The accumulators on the shelf: blocks may only ask for these."""


VARIANTS = ("nominal", "random", "random-structural")
SIMULATED_RIG_KEYS = ("noise_counts", "frame_loss", "seed", "variant", "truth", "rtol")
TRUTH_FILE_KEY = "file"
DEFAULT_RIG_RTOL = 1e-6
"""The simulated rig's own integration tolerance (daq/sim/rig.py RIG_RTOL)."""


@dataclass(frozen=True)
class SimulatedRigConfig:
    """The simulated rig (the sim backend only): the rig it is, and how imperfectly it
    measures (daq/sim/realism.py). The truth (truth_file, truth_overrides, a random
    variant) is sealed: analysis code never reads it, the archive's copy of the campaign
    leaves it out (sealed_campaign_text) and run files record only variant and seed."""

    noise_counts: float = 0.0
    """Gaussian noise on every channel, in ADC counts (1 count = 1/16383 of the range)."""
    frame_loss: float = 0.0
    """Probability that a sensor frame is lost on the bus (recorded as gaps)."""
    seed: int = 0
    """Seeds the noise (with each run's id) and the random variant's draw."""
    variant: Literal["nominal", "random", "random-structural"] = "nominal"
    """random: the open choices and mechanisms drawn from daq/sim/variants.py with seed;
    random-structural: those and the structural differences (draw_variant(seed, structure=True))."""
    truth_file: Path | None = None
    """A parameter file with the rig's own values (relative paths: from the campaign file)."""
    truth_overrides: Mapping[str, float] = field(default_factory=dict)
    """Parameter values of the rig on top of the file and the variant."""
    rtol: float = DEFAULT_RIG_RTOL


WATCH_KEYS = ("enabled", "good_cycles", "warn_hours", "stop_hours")


@dataclass(frozen=True)
class WatchConfig:
    """The `[watch]` table: each periodic run watched against the model while it records
    (model/watch/, docs/watch.md); `regen run --watch` turns it on too."""

    enabled: bool = False
    good_cycles: int = 60
    """Each run's first whole recorded cycles, taken as good: the reference."""
    warn_hours: float = 1.0
    """Mean time between false warnings, in hours of running."""
    stop_hours: float = 10.0
    """Mean time between false stops, in hours of running."""


@dataclass(frozen=True)
class Campaign:
    name: str
    description: str
    sample_rate_hz: float
    manual_step_s: float
    """Time allowed for each manual step (an accumulator change, a set-up change)."""
    rig: RigConfig
    bus: BusConfig
    limits: RigLimits
    blocks: tuple[Block, ...]
    simulated_rig: SimulatedRigConfig = SimulatedRigConfig()
    watch: WatchConfig = WatchConfig()
    metadata: Mapping[str, str | int | float | bool] = field(default_factory=dict)
    """The `[metadata]` table (operator, dut_serial, oil_temperature_c, ...), stored in every run file."""
    source: Path | None = None


TOP_KEYS = (
    "name", "description", "sample_rate_hz", "manual_step_s", "rig", "bus", "limits", "blocks", "simulated_rig",
    "watch", "metadata", "rest_s", "settle_cycles", "settle_s", "record_cycles", "record_s", "repetitions",
)
TIMING_KEYS = ("rest_s", "settle_cycles", "settle_s", "record_cycles", "record_s", "repetitions")
REST_S = 0.5
"""Default rest window of every hydraulic run (docs/campaign.md, "The rest window")."""
BLOCK_KEYS = {
    "sweep": ("excitations", "load_ohm", "accumulator_l"),
    "open_circuit": ("excitations", "accumulator_l"),
    "offline_generator": ("drive_speed_rpm", "load_ohm"),
}
EXCITATION_EXAMPLE = "[{frequency_hz = 1.0, amplitude_m = 0.025}]"


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file; CampaignError names the file, the field and the fix."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CampaignError(
            "(file)",
            "no such file",
            "give the path of a campaign TOML file, e.g. campaigns/quick.toml",
            str(path),
        ) from None
    except IsADirectoryError:
        raise CampaignError(
            "(file)", "is a folder", "give the campaign TOML file itself, e.g. campaigns/quick.toml", str(path)
        ) from None
    except OSError as exc:
        raise CampaignError("(file)", f"cannot be read ({exc.strerror})", "give a readable campaign TOML file",
                            str(path)) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CampaignError(
            "(file)",
            f"not valid TOML: {exc}",
            "correct the TOML syntax where shown",
            str(path),
        ) from None
    try:
        campaign = parse_campaign(data)
        sealed_campaign_text(path.read_text(encoding="utf-8"))
        campaign = _with_truth_file_checked(campaign, path.parent)
    except CampaignError as exc:
        raise exc.in_file(str(path)) from None
    return replace(campaign, source=path)


def _with_truth_file_checked(campaign: Campaign, folder: Path) -> Campaign:
    """The truth file's path from the campaign's folder, read once to check it."""
    truth_file = campaign.simulated_rig.truth_file
    if truth_file is None:
        return campaign
    from model import ParameterError, load_parameters

    resolved = truth_file if truth_file.is_absolute() else folder / truth_file
    try:
        load_parameters(resolved)
    except ParameterError as exc:
        raise CampaignError("simulated_rig.truth", str(exc), "give a parameter file like model/parameter_sets/wang2016.toml") from None
    return replace(campaign, simulated_rig=replace(campaign.simulated_rig, truth_file=resolved))


def parse_campaign(data: Mapping[str, Any]) -> Campaign:
    """Validate a parsed campaign table."""
    fields.reject_unknown(data, TOP_KEYS, "")
    name = fields.text(data, "name", "")
    description = fields.text(data, "description", "", default=name)
    sample_rate_hz = _sample_rate(data)
    manual_step_s = fields.positive(data, "manual_step_s", "", "600", default=600.0)
    rig = _rig(fields.table(data, "rig", ""))
    bus = _bus(fields.table(data, "bus", ""), "bus")
    limits = _limits(fields.table(data, "limits", ""), "limits")
    simulated_rig = _simulated_rig(fields.table(data, "simulated_rig", ""))
    watch = _watch(fields.table(data, "watch", ""))
    metadata = _metadata(fields.table(data, "metadata", ""))
    defaults = _timing_defaults(data)
    blocks = tuple(
        _block(block, i, defaults, rig)
        for i, block in enumerate(fields.table_list(data, "blocks", "", '[{kind = "sweep", ...}]'))
    )
    _reject_repeated_names(blocks)
    return Campaign(
        name=name,
        description=description,
        sample_rate_hz=sample_rate_hz,
        manual_step_s=manual_step_s,
        rig=rig,
        bus=bus,
        limits=limits,
        blocks=blocks,
        simulated_rig=simulated_rig,
        watch=watch,
        metadata=metadata,
    )


def _sample_rate(data: Mapping[str, Any]) -> float:
    """A rate the sensor node can stream: a whole number of hertz in SENSOR_RATE_RANGE_HZ."""
    rate = fields.positive(data, "sample_rate_hz", "", "10000", default=10_000.0)
    low, high = SENSOR_RATE_RANGE_HZ
    if rate != round(rate) or not low <= rate <= high:
        raise CampaignError(
            "sample_rate_hz",
            f"{rate:g} Hz is not a rate the sensor node streams: a whole number of hertz from {low} to {high}"
            + unit_slip(rate, "Hz", low, high),
            "write sample_rate_hz = 1000 (or up to 10000, the paper's rate)",
        )
    return rate


def _watch(data: Mapping[str, Any]) -> WatchConfig:
    """The [watch] table; a campaign without one is not watched (unless regen run --watch)."""
    if not data:
        return WatchConfig()
    fields.reject_unknown(data, WATCH_KEYS, "watch")
    good = fields.count(data, "good_cycles", "watch", 60)
    if good < MIN_GOOD_CYCLES:
        raise CampaignError("watch.good_cycles", f"must be at least {MIN_GOOD_CYCLES} to whiten and calibrate, got {good}",
                            "write good_cycles = 60")
    warn = fields.positive(data, "warn_hours", "watch", "1.0", default=1.0)
    stop = fields.positive(data, "stop_hours", "watch", "10.0", default=10.0)
    if stop < warn:
        raise CampaignError("watch.stop_hours", f"{stop:g} h is shorter than warn_hours = {warn:g} h: a stop is rarer "
                            "than a warning", "write stop_hours = 10 * warn_hours")
    return WatchConfig(fields.flag(data, "enabled", "watch", True), good, warn, stop)


MIN_GOOD_CYCLES = 16
"""model/watch/settings.py's own floor."""


def _simulated_rig(data: Mapping[str, Any]) -> SimulatedRigConfig:
    fields.reject_unknown(data, SIMULATED_RIG_KEYS, "simulated_rig")
    noise = data.get("noise_counts", 0.0)
    if isinstance(noise, bool) or not isinstance(noise, int | float) or not 0 <= noise <= 1000:
        raise CampaignError("simulated_rig.noise_counts", f"must be a number of ADC counts in [0, 1000], got {noise!r}",
                            "noise_counts = 2.0")
    loss = data.get("frame_loss", 0.0)
    if isinstance(loss, bool) or not isinstance(loss, int | float) or not 0 <= loss < 1:
        raise CampaignError("simulated_rig.frame_loss", f"must be a probability in [0, 1), got {loss!r}",
                            "frame_loss = 0.001")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise CampaignError("simulated_rig.seed", f"must be a whole number, got {seed!r}", "seed = 1")
    variant = data.get("variant", "nominal")
    if variant not in VARIANTS:
        raise CampaignError("simulated_rig.variant", f"unknown variant {variant!r}", fields.did_you_mean(str(variant), VARIANTS))
    rtol = data.get("rtol", DEFAULT_RIG_RTOL)
    if isinstance(rtol, bool) or not isinstance(rtol, int | float) or not 1e-10 <= rtol <= 1e-2:
        raise CampaignError("simulated_rig.rtol", f"must be an integration tolerance in [1e-10, 1e-2], got {rtol!r}",
                            "rtol = 1e-6")
    truth_file, overrides = _truth(data.get("truth", {}))
    return SimulatedRigConfig(float(noise), float(loss), seed, variant, truth_file, overrides, float(rtol))


def _truth(truth: object) -> tuple[Path | None, dict[str, float]]:
    """truth = "rig.toml", or a [simulated_rig.truth] table of parameter values with an
    optional file = "rig.toml" under them."""
    if isinstance(truth, str):
        return Path(truth), {}
    if not isinstance(truth, dict):
        raise CampaignError("simulated_rig.truth", f"must be a parameter file's path or a table, got {truth!r}",
                            'truth = "rig.toml", or a [simulated_rig.truth] table such as return_gauge_pa = 0.0')
    table = dict(truth)
    file = table.pop(TRUTH_FILE_KEY, None)
    if file is not None and not isinstance(file, str):
        raise CampaignError("simulated_rig.truth.file", f"must be a path, got {file!r}", 'file = "rig.toml"')
    from model import ParameterError, load_parameters

    schema = load_parameters()
    for name, value in table.items():
        try:
            schema.with_values({name: value}, origin="simulated_rig.truth")
        except ParameterError as exc:
            raise CampaignError(fields.join("simulated_rig.truth", name), str(exc).removeprefix("simulated_rig.truth: "),
                                "use a parameter name of model/parameter_sets/wang2016.toml, with a value in its range"
                                ) from None
    return (None if file is None else Path(file)), {name: float(value) for name, value in table.items()}


_TABLE_HEADER = re.compile(r"^\s*\[\[?\s*([A-Za-z0-9_.\-]+?)\s*\]\]?")


def sealed_campaign_text(text: str) -> str:
    """The campaign file without the simulated rig's truth (its `truth` key and
    [simulated_rig.truth] table), as the archive keeps it. Raises CampaignError if the
    truth is written in a form this cannot cut out."""
    kept, table = [], ""
    for line in text.splitlines(keepends=True):
        header = _TABLE_HEADER.match(line)
        if header:
            table = header.group(1)
        in_truth_table = table == "simulated_rig.truth" or table.startswith("simulated_rig.truth.")
        truth_key = table == "simulated_rig" and re.match(r"\s*truth\s*[=.]", line) is not None
        if in_truth_table or truth_key:
            if header or truth_key:
                kept.append("# (the simulated rig's truth is sealed: not kept in the archive)\n")
            continue
        kept.append(line)
    sealed = "".join(kept)
    if "truth" in tomllib.loads(sealed).get("simulated_rig", {}):
        raise CampaignError("simulated_rig.truth", "is written in a form the archive cannot seal",
                            'write truth = "rig.toml" or a [simulated_rig.truth] table')
    return sealed


def _rig(data: Mapping[str, Any]) -> RigConfig:
    fields.reject_unknown(data, ("name", "accumulators_l"), "rig")
    return RigConfig(
        name=fields.text(data, "name", "rig", default=RigConfig.name),
        accumulators_l=fields.positive_list(
            {"accumulators_l": list(PAPER_ACCUMULATORS_L), **data}, "accumulators_l", "rig", "[0.16, 0.32, 0.50, 0.75]"
        ),
    )


BUS_KEYS = ("interface", "channel", "bitrate", "fd", "data_bitrate", "f_clock_hz", "sample_point_pct",
            "data_sample_point_pct", "options")


def _bus(data: Mapping[str, Any], path: str) -> BusConfig:
    fields.reject_unknown(data, BUS_KEYS, path)
    interface = fields.text(data, "interface", path, default=BusConfig.interface)
    from can.interfaces import VALID_INTERFACES  # python-can is slow to import: only when a bus is named

    if interface not in VALID_INTERFACES:
        raise CampaignError(
            fields.join(path, "interface"),
            f"python-can has no interface {interface!r}",
            fields.did_you_mean(interface, VALID_INTERFACES),
        )
    fd = fields.flag(data, "fd", path, default=BusConfig.fd)
    if not fd:
        raise CampaignError(
            fields.join(path, "fd"),
            "the 10 kHz sensor stream needs CAN FD (docs/can-protocol.md, bus load)",
            "set fd = true, with a data_bitrate of at least 5000000",
        )
    f_clock = data.get("f_clock_hz")
    config = BusConfig(
        interface=interface,
        channel=_channel(data, path),
        fd=fd,
        bitrate=int(fields.positive(data, "bitrate", path, "1000000", default=BusConfig.bitrate)),
        data_bitrate=int(fields.positive(data, "data_bitrate", path, "5000000", default=BusConfig.data_bitrate)),
        f_clock_hz=None if f_clock is None else int(fields.positive(data, "f_clock_hz", path, "80000000")),
        sample_point_pct=_percent(data, "sample_point_pct", path, BusConfig.sample_point_pct),
        data_sample_point_pct=_percent(data, "data_sample_point_pct", path, BusConfig.data_sample_point_pct),
        options=dict(fields.table(data, "options", path)),
    )
    _check_bit_timing(config, path)
    return config


def _percent(data: Mapping[str, Any], key: str, path: str, default: float) -> float:
    value = fields.positive(data, key, path, f"{default:g}", default=default)
    if not 50 <= value < 100:
        raise CampaignError(fields.join(path, key), f"must be a sample point in [50, 100) %, got {value!r}",
                            f"write {key} = {default:g}")
    return value


def _check_bit_timing(config: BusConfig, path: str) -> None:
    """With f_clock_hz, the bit timing must exist for the rates and sample points (PCAN, Kvaser)."""
    if config.f_clock_hz is None:
        return
    from daq.bus import bit_timing

    try:
        bit_timing(config)
    except ValueError as exc:
        raise CampaignError(
            fields.join(path, "f_clock_hz"),
            f"no bit timing at {config.f_clock_hz} Hz for {config.describe()}: {exc}",
            "give the controller clock the interface documents (PCAN-USB FD: f_clock_hz = 80000000)",
        ) from None


def _metadata(data: Mapping[str, Any]) -> dict[str, str | int | float | bool]:
    """Free keys with text, number or true/false values; unit-named keys (oil_temperature_c) encouraged."""
    for key, value in data.items():
        if not key.isidentifier():
            raise CampaignError(fields.join("metadata", key), "is not a plain name",
                                "use letters, digits and _, with the unit in the name: oil_temperature_c = 40")
        if isinstance(value, Mapping | list) or not isinstance(value, str | int | float | bool):
            raise CampaignError(fields.join("metadata", key), f"must be text, a number or true/false, got {value!r}",
                                f'write {key} = "..." (one value per key)')
    return dict(data)


def _channel(data: Mapping[str, Any], path: str) -> str | int:
    channel = data.get("channel", BusConfig.channel)
    if isinstance(channel, bool) or not isinstance(channel, str | int):
        raise CampaignError(
            fields.join(path, "channel"),
            f"must be a name or a number, got {channel!r}",
            'write channel = "can0" (socketcan) or channel = 0 (kvaser)',
        )
    return channel


def _limits(data: Mapping[str, Any], path: str) -> RigLimits:
    defaults = asdict(RigLimits())
    fields.reject_unknown(data, defaults, path)
    return RigLimits(**{key: fields.positive(
        data,
        key,
        path,
        f"{default:g}",
        default=default,
    ) for key, default in defaults.items()})


def _span(data: Mapping[str, Any], what: str, path: str, default: Span | None) -> Span | None:
    cycles, seconds = f"{what}_cycles", f"{what}_s"
    if cycles in data and seconds in data:
        raise CampaignError(
            fields.join(path, seconds),
            f"both {cycles} and {seconds} are given",
            f"keep one of {cycles} or {seconds}",
        )
    if cycles in data:
        return Span(fields.positive(data, cycles, path, "5"), "cycles")
    if seconds in data:
        return Span(fields.positive(data, seconds, path, "5.0"), "s")
    return default


def _timing_defaults(data: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "settle": _span(data, "settle", "", None),
        "record": _span(data, "record", "", None),
        "repetitions": fields.count(data, "repetitions", "", default=1),
        "rest_s": fields.non_negative(data, "rest_s", "", "0.5", default=REST_S),
    }


def _timing(data: Mapping[str, Any], path: str, defaults: dict[str, Any], kind: str) -> Timing:
    spans = {}
    for what in ("settle", "record"):
        span = _span(data, what, path, defaults[what])
        if span is None:
            raise CampaignError(
                fields.join(path, f"{what}_s"),
                f"no {what} duration",
                f"add {what}_cycles = 5 or {what}_s = 5.0 here or at the top of the file",
            )
        if span.unit == "cycles" and kind == "offline_generator":
            raise CampaignError(
                fields.join(path, f"{what}_s"),
                f"offline-generator runs have no excitation cycle to count {what} by",
                f"give {what}_s = 5.0 in this block",
            )
        spans[what] = span
    return Timing(
        spans["settle"],
        spans["record"],
        fields.count(data, "repetitions", path, default=defaults["repetitions"]),
        _rest_s(data, path, defaults["rest_s"], kind),
    )


def _rest_s(data: Mapping[str, Any], path: str, default: float, kind: str) -> float:
    """A hydraulic block's rest window; an offline block has none (no hydraulic circuit)."""
    if kind != "offline_generator":
        return fields.non_negative(data, "rest_s", path, "0.5", default=default)
    if data.get("rest_s", 0) != 0:
        raise CampaignError(
            fields.join(path, "rest_s"),
            "offline-generator runs have no hydraulic circuit to record at rest",
            "remove rest_s from this block (the top-level rest_s applies to hydraulic blocks only)",
        )
    return 0.0


def _block(data: Mapping[str, Any], index: int, defaults: dict[str, Any], rig: RigConfig) -> Block:
    path = f"blocks[{index}]"
    kind = fields.text(data, "kind", path)
    if kind not in BLOCK_KEYS:
        raise CampaignError(
            fields.join(path, "kind"),
            f"unknown block kind {kind!r}",
            fields.did_you_mean(kind, BLOCK_KEYS),
        )
    fields.reject_unknown(data, ("kind", "name", "description", "why", *TIMING_KEYS, *BLOCK_KEYS[kind]), path)
    name = fields.text(data, "name", path, default=f"{kind}-{index + 1}")
    description = str(data.get("description", ""))
    why = str(data.get("why", ""))
    timing = _timing(data, path, defaults, kind)
    if kind == "offline_generator":
        return OfflineGeneratorBlock(
            name=name,
            description=description,
            drive_speed_rpm=fields.positive_list(data, "drive_speed_rpm", path, "[150, 300, 450]"),
            load_ohm=fields.positive_list(data, "load_ohm", path, "[11, 20, 30, 40]"),
            timing=timing,
            why=why,
        )
    excitations = _excitations(data, path, timing)
    accumulators = _accumulators(data, path, rig)
    if kind == "open_circuit":
        return OpenCircuitBlock(
            name=name, description=description, excitations=excitations, accumulator_l=accumulators, timing=timing,
            why=why,
        )
    return SweepBlock(
        name=name,
        description=description,
        excitations=excitations,
        load_ohm=fields.positive_list(data, "load_ohm", path, "[11, 20, 30, 40]"),
        accumulator_l=accumulators,
        timing=timing,
        why=why,
    )


def _excitations(data: Mapping[str, Any], path: str, timing: Timing) -> tuple[Excitation, ...]:
    excitations = []
    for i, item in enumerate(fields.table_list(data, "excitations", path, EXCITATION_EXAMPLE)):
        where = f"{path}.excitations[{i}]"
        fields.reject_unknown(item, ("frequency_hz", "amplitude_m"), where)
        excitation = Excitation(
            fields.positive(item, "frequency_hz", where, "1.0"),
            fields.positive(item, "amplitude_m", where, "0.025"),
        )
        if excitation in excitations:
            raise CampaignError(
                where,
                "repeats an earlier excitation",
                "list each excitation once; use repetitions = N to repeat runs",
            )
        if timing.record.seconds(excitation.frequency_hz) * excitation.frequency_hz < 1.0 - 1e-9:
            raise CampaignError(
                fields.join(path, "record_s"),
                f"records less than one whole cycle at {excitation.frequency_hz:g} Hz",
                f"record at least {1 / excitation.frequency_hz:g} s (or use record_cycles)",
            )
        excitations.append(excitation)
    return tuple(excitations)


def _accumulators(data: Mapping[str, Any], path: str, rig: RigConfig) -> tuple[float, ...]:
    accumulators = fields.positive_list(data, "accumulator_l", path, "[0.16, 0.32]")
    for i, litres in enumerate(accumulators):
        if litres not in rig.accumulators_l:
            shelf = ", ".join(f"{a:g}" for a in rig.accumulators_l)
            raise CampaignError(
                f"{path}.accumulator_l[{i}]",
                f"the rig has no {litres:g} L accumulator (rig.accumulators_l: {shelf})",
                f"use one of {shelf}, or add it to rig.accumulators_l",
            )
    return accumulators


def _reject_repeated_names(blocks: tuple[Block, ...]) -> None:
    for i, block in enumerate(blocks):
        if any(block.name == earlier.name for earlier in blocks[:i]):
            raise CampaignError(
                f"blocks[{i}].name",
                f"repeats the block name {block.name!r}",
                "give every block its own name",
            )
