"""rths: robust stability analysis of real-time hybrid simulation, from Python.

The same library as the ``rths`` command line, one call away: a loop (the rig) is parsed once
and held, and every analysis of the command line takes it with the command's flags as keyword
arguments (``--delay-steps 3`` is ``delay_steps=3``; a list flag takes a Python list or a numpy
array; a switch takes ``True``), with the same defaults and the same checks::

    import rths
    loop = rths.Loop.from_file("studies/loops/benchmark_case1.toml")
    m = rths.margin(loop, compensator="ic")
    m.specimen_scale_margin, m.robust_parametric.specimen_scale_margin.lower_bound

    eq22 = rths.servo_preset("experimental")
    curve = rths.margin(eq22, term="stiffness", fn=np.linspace(0.5, 20, 40))
    curve.fn_hz, curve.nominal, curve.robust        # numpy arrays over the natural frequencies

Each analysis returns a result whose attributes are the keys of the command's JSON
(``result.to_dict()`` is exactly what ``rths <command> ... --json -`` writes for the same loop
and flags), with numpy arrays where the JSON has a list of numbers, and named columns for curves
and time histories (see each result class). Bad input raises :class:`BadInput` (a ValueError)
with the message the command line prints; anything else that fails inside raises RuntimeError.

Long work releases the GIL (threads run analyses in parallel) and takes ``progress=callable``,
called with the fraction done; Ctrl-C stops it at the next step.

Loops: :meth:`Loop.from_file`, :meth:`Loop.from_dict` (the tables and keys of the loop file),
:meth:`Loop.from_toml`, :func:`servo_preset` (``--servo-preset``), :func:`servo` (``--servo``);
:meth:`Loop.with_parameters` sets nominal values of ``[parameters]``, :meth:`Loop.to_toml` writes
the loop file. Analyses: :func:`margin`, :func:`robust_bounds`, :func:`montecarlo`,
:func:`weight`, :func:`conservatism`, :func:`design`, :func:`simulate`, :func:`identify`,
:func:`bode`, :func:`virtual_lab`, :func:`compensator`.
"""

from __future__ import annotations

import copy
import inspect
import math
import numbers
import os
import tempfile

import numpy as np

from . import _core

__all__ = [
    "BadInput", "Loop", "servo_preset", "servo", "Record", "Result",
    "margin", "robust_bounds", "montecarlo", "weight", "conservatism", "design", "simulate",
    "identify", "bode", "virtual_lab", "compensator", "evaluate",
]

BadInput = _core.BadInput
BadInput.__module__ = "rths"
BadInput.__doc__ = (
    "Bad input: a flag, a value, a loop or a file the command line would refuse with exit status 2. "
    "The message is the line the command line prints after 'rths: '. A subclass of ValueError.")


# ---------------------------------------------------------------------------------------------
# The loop
# ---------------------------------------------------------------------------------------------

class Loop:
    """An RTHS rig (the loop file: parameters, actuator, structure, specimen, compensator),
    parsed once by the loop file's own parser and held, so that a sweep does not read or parse
    anything per call.

    Make one with :meth:`from_file`, :meth:`from_dict`, :meth:`from_toml`, :func:`servo_preset` or
    :func:`servo`. Loops are immutable: :meth:`with_parameters` returns a new one.

    Attributes: ``source`` (the name in messages and in every result's ``loop.source``: the
    file's path as given, ``"<dict>"``, ``"--servo-preset NAME"``, ...), ``parameters`` (the
    nominal value of each named parameter), ``uncertain_parameters``, ``is_mdof``.
    """

    __slots__ = ("_handle", "_text", "_spelling", "_base_source", "_overrides")

    def __init__(self):
        raise TypeError("make a Loop with Loop.from_file, Loop.from_dict, Loop.from_toml, rths.servo_preset or rths.servo")

    @classmethod
    def _make(cls, handle, text, spelling, base_source=None, overrides=None):
        loop = object.__new__(cls)
        loop._handle = handle
        loop._text = text
        loop._spelling = spelling  # ("file", path) | ("text",) | ("preset", name) | ("servo", "a3,a2,a1,a0")
        loop._base_source = handle.source if base_source is None else base_source
        loop._overrides = dict(overrides or {})
        return loop

    def __reduce__(self):
        # Pickled as its text and spelling (multiprocessing sends loops to its workers), parsed again there.
        return (Loop._restore, (self._text, self.source, self._spelling, self._base_source, self._overrides))

    @classmethod
    def _restore(cls, text, source, spelling, base_source, overrides):
        return cls._make(_core.parse_loop_text(text, source), text, spelling, base_source, overrides)

    @classmethod
    def from_file(cls, path) -> "Loop":
        """The loop file at ``path`` (TOML), read and checked as ``rths margin --loop PATH`` reads
        it; ``source`` is ``path`` as given, so results equal the command line's for that path."""
        path = os.fspath(path)
        handle, text = _core.read_loop_file(path)
        return cls._make(handle, text, ("file", path))

    @classmethod
    def from_toml(cls, text: str, source: str = "<toml>") -> "Loop":
        """A loop from the text of a loop file; ``source`` names it in messages and results."""
        return cls._make(_core.parse_loop_text(text, source), text, ("text",))

    @classmethod
    def from_dict(cls, tables, source: str = "<dict>") -> "Loop":
        """A loop from the tables and keys of the loop file as a dict, e.g.
        ``{"actuator": {"preset": "tang2018"}, "structure": {"damping_ratio": 0.02}}``
        (what ``tomllib.load`` gives for a loop file). The dict is written as TOML and parsed by
        the loop file's parser: the same checks and messages (numpy arrays and numbers are
        fine). ``source`` names it in messages and in the results' ``loop.source``."""
        if not isinstance(tables, dict):
            raise BadInput(f"Loop.from_dict: the loop's tables must be a dict, got {type(tables).__name__}")
        text = _core.toml_of_dict(tables)
        return cls._make(_core.parse_loop_text(text, source), text, ("text",))

    def with_parameters(self, **values) -> "Loop":
        """A copy with new nominal values of ``[parameters]``: ``loop.with_parameters(ke=1.2e6)``.
        A parameter written as a number becomes the new number; one with a ``sigma``,
        ``relative`` or ``range`` keeps it (a ``relative`` box moves with the nominal; a nominal
        outside its ``range`` is refused). A name that is not in ``[parameters]`` is bad input.
        The new loop's ``source`` says what was changed ("... with ke=1200000.0")."""
        if not values:
            return self
        for name, value in values.items():
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise BadInput(f"{self.source}: with_parameters({name}={value!r}): the nominal value must be a real number")
        text = _core.with_parameters(self._text, self.source, [(k, float(v)) for k, v in values.items()])
        overrides = dict(self._overrides)
        overrides.update({k: float(v) for k, v in values.items()})
        source = self._base_source + " with " + ", ".join(f"{k}={v!r}" for k, v in overrides.items())
        return Loop._make(_core.parse_loop_text(text, source), text, ("text",), self._base_source, overrides)

    def to_toml(self) -> str:
        """The loop as a loop file (TOML): a file's own text (with its comments), else the tables
        written by toml++."""
        return self._text

    def to_dict(self) -> dict:
        """The loop's tables and keys as a dict (the input of :meth:`from_dict`)."""
        return _core.dict_of_toml(self._text, self.source)

    def describe(self) -> dict:
        """The loop as every result echoes it (``result.loop``): source, actuator form, the
        actuator's nominal numerator and denominator, delay, parameters, box, structure and
        conventions; a result's echo also has the command's flags applied (``damping_ratio``
        0.02 where the loop has none)."""
        return self._handle.describe()

    def engine(self) -> dict:
        """Which engine computes what for this loop (every result's ``engine``): whether it is
        the Eq. 1 family over its Eq. 13 box, and if not, why."""
        return self._handle.engine()

    @property
    def source(self) -> str:
        return self._handle.source

    @property
    def parameters(self) -> dict:
        return dict(self._handle.nominal_values)

    @property
    def uncertain_parameters(self) -> list:
        return list(self._handle.uncertain_parameters)

    @property
    def is_mdof(self) -> bool:
        return self._handle.is_mdof

    def __repr__(self):
        kind = "MDOF" if self.is_mdof else "SDOF"
        return f"<rths.Loop {self.source!r} ({kind}, actuator {self.describe()['actuator_form']})>"

    # How the loop is given to a subcommand whose flags are `flags`: the flags and the loops
    # handed over already parsed (by the name --loop gives them).
    def _arguments(self, command, flags):
        kind = self._spelling[0]
        if kind == "preset" and "--servo-preset" in flags:
            return [f"--servo-preset={self._spelling[1]}"], {}
        if kind == "servo" and "--servo" in flags:
            return [f"--servo={self._spelling[1]}"], {}
        if "--loop" in flags:
            return [f"--loop={self.source}"], {self.source: self._handle}
        if "--servo" in flags:
            # virtual-lab and compensator take an Eq. 1 servo only.
            return [f"--servo={_number_list(self._handle.eq1_coefficients(command))}"], {}
        raise BadInput(f"{command}: takes no loop")


def servo_preset(name: str) -> Loop:
    """The loop ``--servo-preset NAME`` stands for: ``tang2018`` (Eq. 12) or ``experimental``
    (Eq. 22), SDOF, the Eq. 13 box of half-width 0.10. Analyses are given ``--servo-preset NAME``,
    so results equal the command line's with that flag."""
    handle = _core.servo_loop("", str(name))
    text = _core.toml_of_dict({"actuator": {"preset": str(name)}, "uncertainty": {"relative": 0.1}})
    return Loop._make(handle, text, ("preset", str(name)))


def servo(coefficients) -> Loop:
    """The loop ``--servo a3,a2,a1,a0`` stands for (the Eq. 1 coefficients), SDOF, the Eq. 13
    box of half-width 0.10."""
    values = [float(x) for x in np.asarray(coefficients, dtype=float).ravel()]
    text_flag = _number_list(values)
    handle = _core.servo_loop(text_flag, "")
    text = _core.toml_of_dict({"actuator": {"coefficients": values}, "uncertainty": {"relative": 0.1}})
    return Loop._make(handle, text, ("servo", text_flag))


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------

def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _view(value, child=None):
    """A JSON value as an attribute gives it: a dict as a Record (of class `child`), a list of
    numbers (None as NaN) as a numpy array, a list of equal-length number lists as a 2-D array,
    a list of dicts as a list of Records."""
    if isinstance(value, dict):
        return (child or Record)(value)
    if isinstance(value, list) and value:
        if all(_is_number(x) or x is None for x in value) and any(_is_number(x) for x in value):
            if all(isinstance(x, int) and not isinstance(x, bool) for x in value):
                return np.array(value, dtype=np.int64)
            return np.array([math.nan if x is None else x for x in value], dtype=float)
        if all(isinstance(x, list) and x and all(_is_number(y) or y is None for y in x) for x in value) \
                and len({len(x) for x in value}) == 1:
            return np.array([[math.nan if y is None else y for y in x] for x in value], dtype=float)
        if all(isinstance(x, dict) for x in value):
            return [(child or Record)(x) for x in value]
        return [_view(x) for x in value]
    return value


def _dig(data, path):
    for part in path.split("."):
        if not isinstance(data, dict):
            return None
        data = data.get(part)
    return data


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if not (k.endswith("_time_s") or k == "threads")}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


class Record:
    """A JSON object of a result: its keys are attributes (``r.nominal.ratio``) and items
    (``r["nominal"]``); a list of numbers is a numpy array, an object a Record. ``to_dict()``
    gives the JSON itself as Python objects."""

    __slots__ = ("_data",)
    _children: dict = {}   # key -> Record class of that object (or of each object of that list)
    _columns: dict = {}    # extra attribute -> function(record); JSON keys come first

    def __init__(self, data: dict):
        object.__setattr__(self, "_data", data)

    def __getattr__(self, name):
        data = object.__getattribute__(self, "_data")
        if name in data:
            return _view(data[name], self._children.get(name))
        column = type(self)._columns.get(name)
        if column is not None:
            return column(self)
        if name.startswith("__"):
            raise AttributeError(name)
        fields = ", ".join(list(data) + list(type(self)._columns))
        raise AttributeError(f"{type(self).__name__} has no field {name!r}; its fields: {fields}")

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __reduce__(self):
        return (type(self), (self._data,))

    def __getitem__(self, key):
        return _view(self._data[key], self._children.get(key))

    def __contains__(self, key):
        return key in self._data

    def __iter__(self):
        return iter(self._data)

    def __len__(self):
        return len(self._data)

    def keys(self):
        """The JSON keys."""
        return self._data.keys()

    def __dir__(self):
        return sorted(set(object.__dir__(self)) | set(self._data) | set(type(self)._columns))

    def __eq__(self, other):
        return isinstance(other, Record) and self._data == other._data

    def __repr__(self):
        keys = list(self._data)
        shown = ", ".join(keys[:10]) + (", ..." if len(keys) > 10 else "")
        return f"<{type(self).__name__} {{{shown}}}>"

    def to_dict(self, reproducible: bool = False) -> dict:
        """The JSON as Python objects (a copy). ``reproducible=True`` leaves out what
        ``rths --reproducible`` leaves out: every ``*_time_s`` field and ``threads``."""
        return _without_timings(self._data) if reproducible else copy.deepcopy(self._data)

    def column(self, path: str, over: str = "points") -> np.ndarray:
        """The dotted JSON path ``path`` of every entry of the list ``over`` as a numpy array
        (null as NaN): ``curve.column("robust.critical_frequency_hz")``."""
        values = [_dig(p, path) for p in self._data.get(over) or []]
        if values and all(isinstance(v, bool) for v in values):
            return np.array(values, dtype=bool)
        return np.array([math.nan if v is None else v for v in values], dtype=float)


class Result(Record):
    """The result of an analysis: the command's JSON (see :class:`Record`)."""

    __slots__ = ()


def _points(path):
    return lambda r: r.column(path)


class MarginCurve(Record):
    """One curve of ``margin`` (``result.curves[i]``): the JSON's keys, and the columns over its
    points as numpy arrays (null as NaN): ``fn_hz``, ``nominal`` (points[].nominal.ratio),
    ``crossing_frequency_hz`` (nominal's), ``robust`` (robust.ratio), ``critical_frequency_hz``,
    ``parametric_exact`` (.ratio), ``vertex_bound`` (.ratio), ``lower_bound`` and ``upper_bound``
    (robust_parametric's certified lower and upper bounds), ``certified``
    (robust_parametric.certified), ``sampled_data`` (sampled_data.ratio, with
    ``sampled_data=True``)."""

    __slots__ = ()
    _columns = {
        "fn_hz": _points("fn_hz"),
        "nominal": _points("nominal.ratio"),
        "crossing_frequency_hz": _points("nominal.crossing_frequency_hz"),
        "robust": _points("robust.ratio"),
        "critical_frequency_hz": _points("critical_frequency_hz"),
        "parametric_exact": _points("parametric_exact.ratio"),
        "vertex_bound": _points("vertex_bound.ratio"),
        "lower_bound": _points("robust_parametric.lower_bound"),
        "upper_bound": _points("robust_parametric.upper_bound"),
        "gap": _points("robust_parametric.gap"),
        "relative_gap": _points("robust_parametric.relative_gap"),
        "certified": _points("robust_parametric.certified"),
        "sampled_data": _points("sampled_data.ratio"),
    }


def _single_curve(name):
    def get(result):
        curves = result._data.get("curves")
        if curves is None:
            raise AttributeError(f"{name}: an MDOF loop's margin has no curves (see specimen_scale_margin, delay_margin_s, ...)")
        if len(curves) != 1:
            raise AttributeError(f"{name}: this margin has {len(curves)} curves (one per term): "
                                 f"result.curves[i].{name} or result.curve('{curves[0]['term']}').{name}")
        return getattr(MarginCurve(curves[0]), name)
    return get


class MarginResult(Result):
    """The result of :func:`margin`: ``rths margin``'s JSON. An SDOF loop has ``curves`` (one
    :class:`MarginCurve` per term); with one curve its columns are the result's too
    (``result.fn_hz``, ``result.nominal``, ``result.robust``, ``result.lower_bound``, ...). An MDOF
    loop has ``stable``, ``specimen_scale_margin``, ``delay_margin_s``, ``robust_parametric``, ..."""

    __slots__ = ()
    _children = {"curves": MarginCurve}
    _columns = {name: _single_curve(name) for name in MarginCurve._columns}

    def curve(self, term: str) -> MarginCurve:
        """The curve of ``term`` (stiffness, mass or damping)."""
        for c in self._data.get("curves") or []:
            if c["term"] == term:
                return MarginCurve(c)
        raise KeyError(f"no curve of term {term!r}")


class RobustBoundsResult(MarginResult):
    """The result of :func:`robust_bounds`: ``rths margin``'s JSON, read as certified bounds.
    SDOF: the columns of :class:`MarginCurve` (``fn_hz``, ``nominal``, ``lower_bound``,
    ``upper_bound``, ``gap``, ``relative_gap``, ``certified``). MDOF: ``lower_bound``,
    ``upper_bound``, ``certified`` of the specimen scale margin, and the whole blocks in
    ``robust_parametric.specimen_scale_margin`` and ``robust_parametric.delay_margin_s``."""

    __slots__ = ()

    def __getattr__(self, name):
        data = object.__getattribute__(self, "_data")
        if name in ("lower_bound", "upper_bound", "certified", "gap", "relative_gap", "status") and "curves" not in data:
            block = _dig(data, "robust_parametric.specimen_scale_margin")
            if block is None:
                raise AttributeError(f"{name}: this loop has no certified bounds (nothing is uncertain)")
            return block[name]
        return super().__getattr__(name)


class BodeResult(Result):
    """The result of :func:`bode`: ``rths bode``'s JSON, with its points as columns:
    ``freq_hz``, ``magnitude``, ``magnitude_db``, ``phase_deg``, ``phase_delay_s``."""

    __slots__ = ()
    _columns = {k: _points(k) for k in ("freq_hz", "magnitude", "magnitude_db", "phase_deg", "phase_delay_s")}


class ConservatismTerm(Record):
    """One term of ``conservatism`` (``result.terms[i]``), with columns over its points:
    ``fn_hz``, ``parametric``, ``paper`` (paper.ratio), ``envelope`` (envelope.ratio),
    ``min_conservatism`` (min_conservatism.ratio)."""

    __slots__ = ()
    _columns = {"fn_hz": _points("fn_hz"), "parametric": _points("parametric"), "paper": _points("paper.ratio"),
                "envelope": _points("envelope.ratio"), "min_conservatism": _points("min_conservatism.ratio")}


class ConservatismResult(Result):
    """The result of :func:`conservatism`: ``rths conservatism``'s JSON; ``terms`` are
    :class:`ConservatismTerm` records with columns."""

    __slots__ = ()
    _children = {"terms": ConservatismTerm}


class DesignResult(Result):
    """The result of :func:`design`: ``rths design``'s JSON; columns over ``designs``:
    ``fn_hz`` and ``margin`` (each design's margin of its objective)."""

    __slots__ = ()

    def _margin(self):
        # The margin's key is its objective's margin name (parametric: parametric_exact).
        keys = {"parametric": "parametric_exact"}
        values = [d.get(keys.get(d["objective"], d["objective"])) for d in self._data["designs"]]
        return np.array([math.nan if v is None else v for v in values], dtype=float)

    _columns = {"fn_hz": lambda r: r.column("fn_hz", over="designs"), "margin": lambda r: r._margin()}


class SimulateResult(Result):
    """The result of :func:`simulate`: ``rths simulate``'s JSON, and the time histories (the
    columns ``--out`` writes) as numpy arrays: ``t`` (time_s), ``ground_acceleration``
    (ground_acceleration_m_s2), ``x_desired`` (desired_displacement_m, the numerical
    substructure's interface displacement), ``x_command`` (command_m, after the compensator),
    ``x_measured`` (achieved_displacement_m), ``specimen_force`` (per unit total mass for SDOF, in
    N for MDOF), ``x_reference`` (reference_displacement_m, the whole structure's; NaN for MDOF);
    ``histories`` holds them by their CSV names."""

    __slots__ = ("_histories",)
    _names = {"t": "time_s", "ground_acceleration": "ground_acceleration_m_s2", "x_desired": "desired_displacement_m",
              "x_command": "command_m", "x_measured": "achieved_displacement_m", "specimen_force": "specimen_force",
              "x_reference": "reference_displacement_m"}

    def __init__(self, data, histories):
        super().__init__(data)
        object.__setattr__(self, "_histories", histories)

    def __reduce__(self):
        return (type(self), (self._data, self._histories))

    def _history(self, csv_name):
        if self._histories is None:
            raise AttributeError("the histories were written to stdout (out='-')")
        return self._histories[csv_name].copy()

    _columns = {name: (lambda r, c=csv: r._history(c)) for name, csv in _names.items()}
    _columns["histories"] = lambda r: {k: v.copy() for k, v in (r._histories or {}).items()}


class VirtualLabResult(Result):
    """The result of :func:`virtual_lab`: ``rths virtual-lab``'s JSON (a summary of the record)
    and the record as numpy arrays: ``t`` (time), ``x_command`` (command), ``x_measured``
    (measured); ``record`` holds them by their CSV names (time, command, measured), ready for
    :func:`identify`."""

    __slots__ = ("_record",)

    def __init__(self, data, record):
        super().__init__(data)
        object.__setattr__(self, "_record", record)

    def __reduce__(self):
        return (type(self), (self._data, self._record))

    _columns = {"t": lambda r: r._record["time"].copy(), "x_command": lambda r: r._record["command"].copy(),
                "x_measured": lambda r: r._record["measured"].copy(),
                "record": lambda r: {k: v.copy() for k, v in r._record.items()}}


# ---------------------------------------------------------------------------------------------
# Flags from keyword arguments, and the in-process run
# ---------------------------------------------------------------------------------------------

_FLAGS = {}  # command -> {flag name: its description from the command's CLI11 declaration}


def _flags(command):
    if command not in _FLAGS:
        _FLAGS[command] = {f["name"]: f for f in _core.command_flags(command)}
    return _FLAGS[command]


def _number(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, numbers.Integral):
        return str(int(x))
    if isinstance(x, numbers.Real):
        return repr(float(x))  # the shortest text that reads back as the same double
    return os.fspath(x) if isinstance(x, os.PathLike) else str(x)


def _number_list(values):
    return ",".join(_number(v) for v in values)


def _value_text(value):
    if isinstance(value, np.ndarray):
        value = value.ravel().tolist()
    if isinstance(value, (list, tuple)):
        return _number_list(value)
    return _number(value)


def _option(name, text):
    # --name=VALUE keeps a value that begins with '-' a value; an empty one is its own token.
    return [f"{name}={text}"] if text else [name, ""]


# Keyword arguments that are the module's, not flags: the JSON is the result.
_RESERVED = {"json": "the result is the JSON (result.to_dict())"}


def _arguments(command, loop, options):
    flags = _flags(command)
    args = [command]
    loops = {}
    # Several loops (evaluate, a controller design over the cases): each as its own --loop.
    for one in (loop if isinstance(loop, (list, tuple)) else [loop]):
        if isinstance(one, (str, os.PathLike)):
            one = Loop.from_file(one)
        if one is None:
            continue
        if not isinstance(one, Loop):
            raise BadInput(f"{command}: the loop must be a rths.Loop (Loop.from_file, Loop.from_dict, servo_preset, ...), "
                           f"a loop file's path or a list of them, got {type(one).__name__}")
        loop_args, one_loops = one._arguments(command, flags)
        args += loop_args
        loops.update(one_loops)
    for key, value in options.items():
        if key in _RESERVED:
            raise BadInput(f"{command}: {key}=: not an option of the module ({_RESERVED[key]})")
        if value is None:
            continue  # not given
        name = "--" + key.replace("_", "-")
        info = flags.get(name)
        if info is not None and info["is_flag"]:
            if value is True or value is np.True_:
                args.append(name)
            elif not (value is False or value is np.False_):
                raise BadInput(f"{name} = {value!r}: a switch, True or False")
        elif info is not None and info["repeatable"] and isinstance(value, (list, tuple)):
            for v in value:
                args += _option(name, _value_text(v))
        else:
            # An unknown name goes to the parser too, which names the nearest flag.
            args += _option(name, _value_text(value))
    return args, loops


def _run(command, loop, options, progress=None, files=()):
    args, loops = _arguments(command, loop, options)
    return _core.run(args + ["--json=-"], loops, list(files), progress)


# The in-memory names of output files the module keeps instead of writing them.
_MEMORY = "<in-memory {}>"


# ---------------------------------------------------------------------------------------------
# The analyses
# ---------------------------------------------------------------------------------------------

def margin(loop=None, /, *, progress=None, **options) -> MarginResult:
    data, _ = _run("margin", loop, options, progress)
    return MarginResult(data)


def robust_bounds(loop=None, /, *, progress=None, **options) -> RobustBoundsResult:
    if options.get("no_parametric"):
        raise BadInput("robust_bounds: no_parametric=True leaves out the bounds it computes (use margin)")
    data, _ = _run("margin", loop, options, progress)
    return RobustBoundsResult(data)


def montecarlo(loop=None, /, *, progress=None, **options) -> Result:
    data, _ = _run("montecarlo", loop, options, progress)
    return Result(data)


def weight(loop=None, /, *, progress=None, **options) -> Result:
    data, _ = _run("weight", loop, options, progress)
    return Result(data)


def conservatism(loop=None, /, *, progress=None, **options) -> ConservatismResult:
    data, _ = _run("conservatism", loop, options, progress)
    return ConservatismResult(data)


def design(loop=None, /, *, progress=None, **options) -> DesignResult:
    data, _ = _run("design", loop, options, progress)
    return DesignResult(data)


def evaluate(loops=None, /, *, progress=None, **options) -> Result:
    data, _ = _run("evaluate", loops, options, progress)
    return Result(data)


def simulate(loop=None, /, *, progress=None, **options) -> SimulateResult:
    out = options.get("out")
    if out is None:
        memory = _MEMORY.format("histories.csv")
        data, files = _run("simulate", loop, dict(options, out=memory), progress, files=[memory])
        data["histories_csv"] = None  # what the command writes without --out
        return SimulateResult(data, _core.csv_columns(files[memory]))
    data, _ = _run("simulate", loop, options, progress)
    out = os.fspath(out)
    if out == "-":
        return SimulateResult(data, None)
    with open(out, encoding="utf-8") as f:
        return SimulateResult(data, _core.csv_columns(f.read()))


def virtual_lab(loop=None, /, *, progress=None, **options) -> VirtualLabResult:
    out = options.get("out")
    if out is None:
        memory = _MEMORY.format("record.csv")
        data, files = _run("virtual-lab", loop, dict(options, out=memory), progress, files=[memory])
        data["out"] = None  # kept in memory: result.t, result.x_command, result.x_measured
        return VirtualLabResult(data, _core.csv_columns(files[memory]))
    data, _ = _run("virtual-lab", loop, options, progress)
    out = os.fspath(out)
    if out == "-":
        raise BadInput("virtual_lab: out='-' writes the record to stdout; leave out out= to get it as arrays")
    with open(out, encoding="utf-8") as f:
        return VirtualLabResult(data, _core.csv_columns(f.read()))


_ARRAYS = "<arrays>"


def identify(data=None, /, *, t=None, command=None, measured=None, force=None, loop=None, progress=None, **options) -> Result:
    arrays = [a for a in (t, command, measured, force) if a is not None]
    if data is not None and arrays:
        raise BadInput("identify: give the record as data=FILE or as arrays (t, command, measured), not both")
    with tempfile.TemporaryDirectory(prefix="rths-identify-") as tmp:
        if arrays:
            if command is None or measured is None:
                raise BadInput("identify: the record's arrays need command= and measured= (and t=, or sample_rate=)")
            columns = {"time": t, "command": command, "measured": measured, "force": force}
            columns = {k: np.asarray(v, dtype=float).ravel() for k, v in columns.items() if v is not None}
            lengths = {k: len(v) for k, v in columns.items()}
            if len(set(lengths.values())) != 1:
                raise BadInput("identify: the record's arrays differ in length (" + ", ".join(f"{k} {n}" for k, n in lengths.items()) + ")")
            for flag in ("time_column", "command_column", "measured_column", "force_column"):
                if options.get(flag) is not None:
                    raise BadInput(f"identify: {flag}= names a column of data=FILE, not of arrays")
            path = os.path.join(tmp, "arrays.csv")
            np.savetxt(path, np.column_stack(list(columns.values())), fmt="%.17g", delimiter=",",
                       header=",".join(columns), comments="")
            data = path
            if force is not None:
                options = dict(options, force_column="force")
        if data is not None:
            options = dict(options, data=data)
        if isinstance(loop, Loop):
            if loop._spelling[0] == "file":
                loop = loop._spelling[1]
            else:
                grey = os.path.join(tmp, "loop.toml")
                with open(grey, "w", encoding="utf-8") as f:
                    f.write(loop.to_toml())
                loop = grey
        if loop is not None:
            options = dict(options, loop=loop)
        try:
            result, _ = _run("identify", None, options, progress)
        except BadInput as e:
            if arrays:
                raise BadInput(str(e).replace(data, _ARRAYS)) from None
            raise
    if arrays:
        result["record"]["path"] = _ARRAYS
    return Result(result)


def bode(loop=None, /, *, progress=None, **options) -> BodeResult:
    data, _ = _run("bode", loop, options, progress)
    return BodeResult(data)


def compensator(loop=None, /, *, progress=None, **options) -> Result:
    data, _ = _run("compensator", loop, options, progress)
    return Result(data)


# ---------------------------------------------------------------------------------------------
# Documentation from the commands' own flag declarations
# ---------------------------------------------------------------------------------------------

_LIST_FLAGS = {"--fn", "--freq", "--servo", "--true-servo", "--fit"}
_LOOP_FLAGS = {"--loop", "--servo", "--servo-preset"}


def _python_default(flag):
    text = flag["default"]
    if flag["is_flag"]:
        return False
    if flag["repeatable"]:
        return None
    if text == "":
        return None
    kind = flag["type"].split()[0] if flag["type"] else ""
    try:
        if kind == "FLOAT":
            return float(text)
        if kind in ("INT", "UINT"):
            return int(text)
    except ValueError:
        return None
    return text


def _type_text(flag):
    if flag["is_flag"]:
        return "bool"
    kind = flag["type"].split()[0] if flag["type"] else "TEXT"
    base = {"FLOAT": "float", "INT": "int", "UINT": "int"}.get(kind, "str")
    if flag["name"] in _LIST_FLAGS:
        return "str | sequence of numbers"
    if flag["repeatable"]:
        return "str | list of str"
    return base


_DOCS = {
    "margin": ("rths margin", MarginResult, """Allowable specimen ratio over natural frequency (SDOF), or an MDOF loop's stability, specimen
scale margin and delay margin: nominal (exact crossing), robust (Eq. 8) and the box margins
(vertex bound, Edge Theorem where exact, certified bounds). ``rths margin`` with the same loop and
flags gives the same JSON."""),
    "robust_bounds": ("rths margin", RobustBoundsResult, """Certified lower and upper bounds of the margin over the loop's parameter box (each point's
``robust_parametric``; MDOF: the specimen scale margin and the delay margin). The command line
computes them in ``rths margin``: this is that command (with the box margins on), its result
read as bounds."""),
    "montecarlo": ("rths montecarlo", Result, """Monte Carlo validation: random plants from the loop's box (or ``table1=True``: the paper's
Table 1). ``threads=`` does not change the result."""),
    "weight": ("rths weight", Result, """A rational uncertainty weight of order 1-4 fitted by Ipopt to the true envelope of the loop's
box, certified, beside the paper's Eq. 14 weight."""),
    "conservatism": ("rths conservatism", ConservatismResult, """How much of the margin over the box the paper's weight, the box's true envelope and fitted weights
give away, and the minimum-conservatism margin, for any SDOF loop: against the exact box margin on the
Eq. 1 family (``parametric``), else against the certified bounds of its box (``parametric`` is None)."""),
    "design": ("rths design", DesignResult, """A compensator's free parameters tuned for the largest margin under pole-radius, noise-gain and
tracking constraints, beside the paper setting (SDOF loops); or, for loops with a ``[controller]`` (a Loop
or a list of them: the cases designed together), the tracking controller's parameters for the largest
certified margin over all of them."""),
    "simulate": ("rths simulate", SimulateResult, """A virtual RTHS in the time domain under a ground motion (``ground_motion=`` a PEER .AT2 file),
with a stability verdict and the time histories as numpy arrays. Without ``out=`` the histories
are kept in memory and ``to_dict()["histories_csv"]`` is None, as without ``--out``."""),
    "identify": ("rths identify", Result, """Identification from a lab record: ``identify("lab.csv", ...)`` (``--data``), or the record as
arrays ``identify(t=..., command=..., measured=..., force=None)`` (written to a temporary CSV at full
precision; the result's ``record.path`` is then "<arrays>"). ``loop=`` (the grey box of
``model="loop"``) takes a Loop or a path."""),
    "bode": ("rths bode", BodeResult, """The frequency response of the loop's actuator (its rational part and transport delay at the
nominal parameters) at ``freq=`` (a list, an array or "START:STOP:COUNT")."""),
    "virtual_lab": ("rths virtual-lab", VirtualLabResult, """A lab record (time, command, measured) of the loop's Eq. 1 actuator with effects it lacks
(``effect=["transport_delay:delay_s=0.002", ...]``). Without ``out=`` the record is kept in memory
(``result.t``, ``result.x_command``, ``result.x_measured``) and ``to_dict()["out"]`` is None."""),
    "evaluate": ("rths evaluate", Result, """The RTHS benchmark's procedure: every loop of ``loops`` (a Loop, a path or a list of them: the
partitioning cases) under every ``ground_motion=`` record (a list), trial 1 nominal and ``trials - 1``
plants drawn from the loop's distributions, with its instrumentation; J1-J9 of each trial, their
nominal, mean, std and max, and the loop's margins (``rths evaluate``'s JSON)."""),
    "compensator": ("rths compensator", Result, """A delay compensator C(z) from its formula (``kind=`` lae, ic or plc), its Tustin C(s), DC gain
and agreement limit; the loop (an Eq. 1 servo) gives the estimated delay when none is given."""),
}

_COMMAND = {"margin": "margin", "robust_bounds": "margin", "montecarlo": "montecarlo", "weight": "weight",
            "conservatism": "conservatism", "design": "design", "simulate": "simulate", "identify": "identify",
            "bode": "bode", "virtual_lab": "virtual-lab", "compensator": "compensator", "evaluate": "evaluate"}


def _document(function):
    name = function.__name__
    command = _COMMAND[name]
    title, result_class, text = _DOCS[name]
    flags = [f for f in _core.command_flags(command) if f["name"] not in ("--json",) and f["name"].startswith("--")]
    loop_flags = [f["name"] for f in flags if f["name"] in _LOOP_FLAGS]
    if name == "identify":
        loop_text = ("data: the record file (--data), or None with the arrays t, command, measured (and force).\n"
                     "loop: the grey box's loop (--loop): a Loop or a path.")
        flags = [f for f in flags if f["name"] not in ("--data", "--loop")]
    else:
        if "--loop" in loop_flags:
            spellings = "a file loop as --loop PATH (any other loop handed over parsed under its source)"
            if "--servo-preset" in loop_flags:
                spellings += ", a preset as --servo-preset NAME, coefficients as --servo a3,a2,a1,a0"
        else:
            spellings = "a preset as --servo-preset NAME, any other Eq. 1 loop as --servo a3,a2,a1,a0"
        names = [f[2:].replace("-", "_") + "=" for f in loop_flags]
        loop_text = (f"loop: a rths.Loop (or a loop file's path); the command gets {spellings}.\n"
                     f"    None: give {', '.join(names)} as keyword argument{'s' if len(names) > 1 else ''} instead.")
        flags = [f for f in flags if f["name"] not in _LOOP_FLAGS]
    # The module draws no bars on stderr: progress= takes them.
    flags = [f for f in flags if f["name"] != "--quiet"]
    lines = [text, "", f"Returns :class:`rths.{result_class.__name__}` (``to_dict()`` is ``{title} ... --json -``).", "",
             loop_text,
             "progress: a callable taking the fraction done (0 to 1), called as the work advances (an analysis of",
             "    several stages, such as several terms, runs from 0 to 1 per stage) and at the end.", "",
             f"Options: the flags of ``{title}``, with '-' as '_' (a switch takes True). An option left out is a flag",
             "not given: the loop file's value where it has one, else the default shown.", ""]
    parameters = [inspect.Parameter("loop" if name != "identify" else "data", inspect.Parameter.POSITIONAL_ONLY, default=None)]
    if name == "identify":
        for extra in ("t", "command", "measured", "force", "loop"):
            parameters.append(inspect.Parameter(extra, inspect.Parameter.KEYWORD_ONLY, default=None))
    for f in flags:
        key = f["name"][2:].replace("-", "_")
        default = _python_default(f)
        shown = ("False" if f["is_flag"] else "none" if f["repeatable"] else f["default"] if f["default"]
                 else "required" if f["required"] else "not given")
        lines.append(f"{key} : {_type_text(f)}, default {shown}")
        lines.append(f"    {f['description']}")
        parameters.append(inspect.Parameter(key, inspect.Parameter.KEYWORD_ONLY, default=default))
    parameters.append(inspect.Parameter("progress", inspect.Parameter.KEYWORD_ONLY, default=None))
    function.__doc__ = "\n".join(lines)
    function.__signature__ = inspect.Signature(parameters, return_annotation=result_class)


for _f in (margin, robust_bounds, montecarlo, weight, conservatism, design, simulate, identify, bode, virtual_lab, compensator, evaluate):
    _document(_f)
del _f
