"""The one TOML loader of scenario files.

The loader checks types and ranges against the fields of :mod:`.schema` and rejects unknown
keys with the nearest valid key as a suggestion (``difflib.get_close_matches``). A key
that was removed (:data:`~.faults.REMOVED_FAULT_KEYS`) is dropped at the value that did
nothing, as an older run's scenario.toml writes it, and otherwise rejected with what
replaces it.
``--set KEY=VALUE`` overrides go through the same checks, and ``scenario.presets`` lays
built-in presets under a file's keys. :func:`dump_toml` writes the fully resolved scenario
(every default written out), and loading that file again gives an equal
:class:`~.schema.Scenario`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
import typing
from importlib import resources
from pathlib import Path
from typing import Any

from vision_transport.config.faults import DRIFT_KEYS, REMOVED_FAULT_KEYS
from vision_transport.config.layout import resolve_layout
from vision_transport.config.plant import validate_plant
from vision_transport.config.presets import read_preset
from vision_transport.config.schema import ConstraintConfig, Scenario
from vision_transport.errors import ConfigError


def _tuple_item_type(tp: Any) -> type | None:
    """For ``tuple[X, ...]`` return X, else None."""
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0]
    return None


def _suggest(key: str, valid: list[str]) -> str:
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    if close:
        return f"unknown key (did you mean '{close[0]}'?)"
    return f"unknown key (valid: {', '.join(sorted(valid))})"


def _removed(dotted: str, value: Any, source: str) -> bool:
    """Whether ``dotted`` is a removed key (:data:`REMOVED_FAULT_KEYS`) to drop: True at
    the value that did nothing there, so that the scenario.toml of a run or study written
    before the removal (every key written out) still loads and means what it meant.

    Raises:
        ConfigError: any other value of a removed key, naming what replaces it (it would
            have changed the run, and silently ignoring it would not).
    """
    if dotted not in REMOVED_FAULT_KEYS:
        return False
    no_op, instead = REMOVED_FAULT_KEYS[dotted]
    if value == no_op and not isinstance(value, bool):
        return True
    raise ConfigError(source, dotted, f"removed; {instead}")


def _coerce(value: Any, tp: Any, meta: dict, source: str, key: str) -> Any:
    """Check one scalar against its declared type and range."""
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer() and abs(value) >= 2.0**63:
                raise ConfigError(source, key, f"number out of range, got {value!r}")
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(source, key, f"expected an integer, got {value!r}")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(source, key, f"expected a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:
            raise ConfigError(source, key, f"number out of range, got {value}") from None
        if math.isnan(value):
            raise ConfigError(source, key, "NaN is not allowed")
        if math.isinf(value):
            if meta.get("allow_inf"):
                return value
            raise ConfigError(source, key, f"must be a finite number, got {value}")
    elif tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"expected a string, got {value!r}")
        choices = meta.get("choices")
        if choices and value not in choices:
            close = difflib.get_close_matches(value, list(choices), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(source, key, f"{value!r} is not one of {', '.join(choices)}{hint}")
        return value
    lo, hi = meta.get("lo"), meta.get("hi")
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    if lo is not None:
        if meta.get("lo_open") and not value > lo:
            raise ConfigError(source, key, f"must be > {lo}{unit}, got {value}")
        if not meta.get("lo_open") and not value >= lo:
            raise ConfigError(source, key, f"must be >= {lo}{unit}, got {value}")
    if hi is not None and not value <= hi:
        raise ConfigError(source, key, f"must be <= {hi}{unit}, got {value}")
    return value


def _build(cls: type, data: Any, source: str, prefix: str) -> Any:
    """Build dataclass ``cls`` from a TOML table, rejecting unknown keys."""
    if not isinstance(data, dict):
        raise ConfigError(source, prefix, f"expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if key not in fields:
            if _removed(dotted, value, source):
                continue
            raise ConfigError(source, dotted, _suggest(key, list(fields)))
        tp = hints[key]
        item = _tuple_item_type(tp)
        if dataclasses.is_dataclass(tp):
            kwargs[key] = _build(tp, value, source, dotted)
        elif item is str:
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise ConfigError(source, dotted, f"expected an array of strings, got {value!r}")
            kwargs[key] = tuple(value)
        elif item is float:
            meta = dict(fields[key].metadata)
            n = meta.get("length")
            if not isinstance(value, list) or (n is not None and len(value) != n):
                size = f"{n} " if n is not None else ""
                raise ConfigError(source, dotted,
                                  f"expected an array of {size}numbers, got {value!r}")
            kwargs[key] = tuple(_coerce(v, float, meta, source, f"{dotted}[{k}]")
                                for k, v in enumerate(value))
        elif item is not None:
            if not isinstance(value, list):
                raise ConfigError(source, dotted, "expected an array of tables ([[" + key + "]])")
            kwargs[key] = tuple(
                _build(item, v, source, f"{dotted}[{n}]") for n, v in enumerate(value))
        else:
            kwargs[key] = _coerce(value, tp, dict(fields[key].metadata), source, dotted)
    return cls(**kwargs)


def validate(sc: Scenario, source: str) -> Scenario:
    """Cross-field checks that single-key ranges cannot express."""
    if not sc.followers:
        raise ConfigError(source, "followers", "at least one [[followers]] table is required")
    cam = sc.camera
    if cam.far_m <= cam.near_m:
        raise ConfigError(source, "camera.far_m", "must be greater than camera.near_m")
    if sc.leader.wait_stop > 0.0 and sc.leader.wait_start >= sc.leader.wait_stop:
        raise ConfigError(source, "leader.wait_start", "must be less than leader.wait_stop")
    if sc.leader.d_t_m >= sc.lidar.range_m:
        raise ConfigError(source, "leader.d_t_m",
                          f"must be below the lidar range d_r = {sc.lidar.range_m} m")
    if cam.rate_hz > 1.0 / sc.scenario.dt_s + 1e-9:
        raise ConfigError(source, "camera.rate_hz",
                          f"must not exceed the control rate 1/dt = {1.0 / sc.scenario.dt_s:g} Hz")
    if sc.tag.side_panels and len({sc.tag.id, sc.tag.left_id, sc.tag.right_id}) != 3:
        raise ConfigError(source, "tag.left_id", "the three leader tags need distinct ids")
    lay = sc.layout
    for lo_key, hi_key in (("goal_distance_min_m", "goal_distance_max_m"),
                           ("goal_bearing_min_rad", "goal_bearing_max_rad"),
                           ("obstacles_min", "obstacles_max"),
                           ("radius_min_m", "radius_max_m"),
                           ("box_side_min_m", "box_side_max_m"),
                           ("wall_opening_min_w", "wall_opening_max_w"),
                           ("chicane_count_min", "chicane_count_max"),
                           ("chicane_overlap_min_w", "chicane_overlap_max_w"),
                           ("clutter_count_min", "clutter_count_max"),
                           ("narrow_length_min_w", "narrow_length_max_w"),
                           ("behind_clearance_min_w", "behind_clearance_max_w"),
                           ("crossing_count_min", "crossing_count_max"),
                           ("crossing_speed_min_mps", "crossing_speed_max_mps"),
                           ("crossing_dwell_min_s", "crossing_dwell_max_s")):
        if getattr(lay, lo_key) > getattr(lay, hi_key):
            raise ConfigError(source, f"layout.{hi_key}", f"must be >= layout.{lo_key}")
    _validate_faults(sc, source)
    validate_plant(sc, source)
    for n, c in enumerate(sc.constraints):
        if not c.lower < c.upper:
            raise ConfigError(source, f"constraints[{n}].upper", "must be greater than lower")
        _check_expression(c, source, f"constraints[{n}].expr")
    return sc


def _check_expression(c: ConstraintConfig, source: str, key: str) -> None:
    """Compile a scalable constraint's expression now, so that a bad one (syntax, an
    unknown name or call, attribute access, too long, no finite bound) is bad input found
    by the loader, not an error once the run has started."""
    from vision_transport.control.expressions import ExpressionError, expression_constraint

    try:
        expression_constraint(c.expr, c.lower, c.upper, c.gamma, c.name)
    except ExpressionError as exc:
        raise ConfigError(source, key, str(exc)) from None


def _validate_faults(sc: Scenario, source: str) -> None:
    """``[faults]``'s cross-field checks: robots that exist, intervals that end after
    they start, drift errors only on drift intervals, a bursty channel that can reach
    its loss rate."""
    fa, n_f = sc.faults, len(sc.followers)
    followers = [f"f{k}" for k in range(1, n_f + 1)]
    for n, iv in enumerate(fa.intervals):
        key = f"faults.intervals[{n}]"
        leader = iv.kind in ("lidar_outage", "motor_stop", "odometry_drift")
        allowed = (["leader"] if leader else []) + followers + (
            ["all"] if iv.kind == "odometry_drift" else [])
        if iv.robot not in allowed:
            raise ConfigError(source, key + ".robot",
                              f"{iv.robot!r} is not one of {', '.join(allowed)}")
        if not iv.end_s > iv.start_s:
            raise ConfigError(source, key + ".end_s", "must be greater than start_s")
        for name in DRIFT_KEYS:
            if iv.kind != "odometry_drift" and getattr(iv, name) != 0.0:
                raise ConfigError(source, f"{key}.{name}",
                                  f"only kind = 'odometry_drift' reads it, not {iv.kind!r}")
    if fa.comms_loss_rate > 0.0:
        # Gilbert-Elliott: p(good -> bad) = L / (b (1 - L)) must be a probability.
        p = fa.comms_loss_rate / (fa.comms_burst_mean * (1.0 - fa.comms_loss_rate))
        if p > 1.0:
            raise ConfigError(source, "faults.comms_burst_mean",
                              f"too short for a loss rate of {fa.comms_loss_rate:g} (needs "
                              f">= {fa.comms_loss_rate / (1.0 - fa.comms_loss_rate):g})")
    if fa.occlusion_period_s and fa.occlusion_period_s <= fa.occlusion_mean_s:
        raise ConfigError(source, "faults.occlusion_period_s",
                          "must be greater than faults.occlusion_mean_s")


def from_dict(data: dict, source: str = "<dict>", keep_duration: bool = False) -> Scenario:
    """Build and validate a :class:`Scenario` from parsed TOML data; a ``[layout] kind =
    "random"`` is drawn here (:func:`vision_transport.config.layout.resolve_layout`;
    ``keep_duration``: leave ``scenario.duration_s`` as given)."""
    sc = validate(_build(Scenario, data, source, ""), source)
    if sc.layout.kind == "random":
        drawn = resolve_layout(sc, source, keep_duration=keep_duration)
        # A crowd brings its own followers: what depends on them is checked again.
        sc = drawn if drawn.followers == sc.followers else validate(drawn, source)
    return sc


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (``vision_transport/scenarios/*.toml``)."""
    root = resources.files("vision_transport.scenarios")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def read_scenario_data(spec: str) -> tuple[dict, str]:
    """Parse a built-in name or a .toml path into raw TOML data and its source name.

    Raises:
        ConfigError: unknown name, unreadable file or malformed TOML.
    """
    path = Path(spec)
    if spec.endswith(".toml") or path.exists() or "/" in spec:
        source = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(source, "", f"cannot read file ({exc.strerror})") from None
    else:
        names = builtin_names()
        if spec not in names:
            close = difflib.get_close_matches(spec, names, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (built-in: {', '.join(names)})"
            raise ConfigError(spec, "", "unknown scenario" + hint)
        source = f"{spec} (built-in)"
        text = resources.files("vision_transport.scenarios").joinpath(spec + ".toml").read_text(
            encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, "", f"malformed TOML: {exc}") from None
    return data, source


def _parse_value(text: str) -> Any:
    """Parse the VALUE of ``--set KEY=VALUE`` as a TOML value, falling back to a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``KEY=VALUE`` strings to raw scenario data (a deep copy is returned).

    KEY is a dotted path; ``followers.0.q_m`` or ``followers[0].q_m`` index an array.
    """
    import copy

    out = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise ConfigError("--set", item, "expected KEY=VALUE")
        key, raw = item.split("=", 1)
        key = key.strip()
        parts = key.replace("[", ".").replace("]", "").split(".")
        node: Any = out
        for n, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError("--set", key, f"no element {part!r} in this array")
                node = node[int(part)]
            else:
                nxt = node.get(part)
                if nxt is None:
                    follow = parts[n + 1]
                    node[part] = [] if follow.isdigit() else {}
                    nxt = node[part]
                node = nxt
        last = parts[-1]
        if isinstance(node, list):
            raise ConfigError("--set", key, "cannot replace a whole array element")
        node[last] = _parse_value(raw.strip())
    return out


def load_scenario(spec: str, overrides: list[str] | None = None) -> Scenario:
    """Load a built-in scenario by name or a .toml file, with ``--set`` overrides applied.

    Raises:
        ConfigError: naming the file and key of the first problem found.
    """
    data, source = read_scenario_data(spec)
    # The presets the file names (or a --set of scenario.presets) go under the file's
    # keys first, so that an override can reach into what only a preset supplies.
    meta = data.get("scenario")
    names = meta.get("presets") if isinstance(meta, dict) else None
    for item in overrides or ():
        key, _, raw = item.partition("=")
        if key.strip() == "scenario.presets":
            names = _parse_value(raw.strip())
    data = _lay_presets(data, source, names)
    if overrides:
        data = apply_overrides(data, overrides)
    # A duration given on the command line outlasts a random layout's own (scenario files
    # set one for their own goal).
    keep = any(o.split("=", 1)[0].strip() == "scenario.duration_s" for o in overrides or ())
    return from_dict(data, source, keep_duration=keep)


def _merge(base: dict, top: dict) -> dict:
    """``top`` laid over ``base``: tables merged key by key, anything else (arrays of
    tables among them) replaced whole; a new dict."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _lay_presets(data: dict, source: str, names: Any) -> dict:
    """``scenario.presets = names``: each named built-in preset laid under ``data`` in
    order (a later one over an earlier, ``data``'s own keys over all).

    Raises:
        ConfigError: ``names`` not an array of strings, or an unknown name.
    """
    if not names:
        return data
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ConfigError(source, "scenario.presets",
                          f"expected an array of preset names, got {names!r}")
    base: dict = {}
    for name in names:
        try:
            preset = read_preset(name)
        except ConfigError as exc:
            raise ConfigError(source, "scenario.presets", f"{name!r}: {exc.problem}") from None
        base = _merge(base, {k: v for k, v in preset.items() if k != "description"})
    return _merge(base, data)


def to_dict(obj: Any) -> Any:
    """Plain TOML-ready data (dicts, lists, scalars) of a config dataclass."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def dump_toml(sc: Scenario) -> str:
    """The fully resolved scenario as TOML text (every default written out)."""
    import tomli_w

    return tomli_w.dumps(to_dict(sc))
