"""Declared parameters: each setting is one dataclass field with its check and its help.

A parameter class is a frozen dataclass that derives from ``Params`` and declares its
settings with ``param(default, help, check)``.  From that one declaration follow the
validation (``__post_init__`` runs every field's check, in declaration order, so a bound
may depend on a field declared before it), the JSON form (``to_dict`` / ``from_dict``:
tuples as lists, enumerations as their values, nested parameter classes as mappings) and,
in ``host.commands.options``, the command-line options.

The checks are made by the builders below (``integer``, ``number``, ``probability``,
``choice``, ``flag``, ``nested``) around ``machine.checks``, so every message has the same
form and names the parameter (with the class's ``PREFIX``, e.g. "interface parameter").
"""

from dataclasses import MISSING, dataclass, field, fields
from enum import Enum

from .checks import check_choice, check_int, check_number, check_probability, known_fields
from .errors import ConfigError

__all__ = ["Params", "Spec", "param", "checker", "integer", "number", "probability", "choice",
           "flag", "nested", "params_of", "json_value"]


@dataclass(frozen=True)
class Spec:
    """How one parameter is checked and described."""

    #: ``check(value, name, obj) -> value``: the value normalised, or a ``ConfigError``
    check: object
    #: what the parameter is, for ``--help`` (without its default)
    help: str
    #: whether ``cbm evolve`` offers it as an option
    option: bool = True
    #: the default as ``--help`` says it (None: the field's default)
    default_text: str = None
    #: the option's type for argparse (``int``, ``float``, ``str``) and its choices
    type: object = str
    choices: tuple = None


def param(default, help, check, *, option=True, default_text=None, factory=None):
    """A dataclass field declared with its check (a builder's result) and its help."""
    kind, choices = getattr(check, "option_type", (str, None))
    spec = Spec(check, help, option, default_text, kind, choices)
    if factory is not None:
        return field(default_factory=factory, metadata={"param": spec})
    return field(default=default, metadata={"param": spec})


def checker(type=str, choices=None):
    """Mark ``check(value, name, obj)`` as a parameter check whose option takes ``type``
    (``int``, ``float``, ``str``) and, if given, one of ``choices``."""
    def mark(check):
        check.option_type = (type, None if choices is None else tuple(choices))
        return check
    return mark


def _bound(b, obj):
    return b(obj) if callable(b) else b


def integer(lo=None, hi=None):
    """An integer (not a bool) in ``lo..hi``; a bound may be ``f(obj)`` of earlier fields."""
    def check(v, name, obj):
        return check_int(v, name, _bound(lo, obj), _bound(hi, obj))
    check.option_type = (int, None)
    return check


def number(lo, hi):
    """A finite real number in ``lo..hi``, as a float."""
    def check(v, name, obj):
        return check_number(v, name, _bound(lo, obj), _bound(hi, obj))
    check.option_type = (float, None)
    return check


def probability(optional=False):
    """A probability in [0, 1], as a float (``optional``: None is kept)."""
    def check(v, name, obj):
        return v if optional and v is None else check_probability(v, name)
    check.option_type = (float, None)
    return check


def choice(choices):
    """A member of the ``StrEnum`` ``choices`` (given as itself or its value)."""
    def check(v, name, obj):
        return check_choice(v, choices, name)
    check.option_type = (str, tuple(c.value for c in choices))
    return check


def flag():
    """``True`` or ``False``."""
    def check(v, name, obj):
        if not isinstance(v, bool):
            raise ConfigError(f"{name} must be true or false")
        return v
    return check


def nested(cls):
    """An instance of the parameter class ``cls`` (a mapping is read with ``from_dict``)."""
    def check(v, name, obj):
        if isinstance(v, dict):
            return cls.from_dict(v)
        if not isinstance(v, cls):
            raise ConfigError(f"{name} must be {cls.__name__}")
        return v
    check.nested = cls
    return check


def params_of(cls):
    """``[(field, Spec)]`` of a parameter class, in declaration order."""
    return [(f, f.metadata["param"]) for f in fields(cls) if "param" in f.metadata]


def json_value(v):
    """A parameter's value in the JSON form: a nested class (or a value with ``to_dict``) as
    a mapping, an enumeration by its value, a tuple as a list."""
    if hasattr(v, "to_dict"):                  # a parameter class, or a value with a JSON form
        return v.to_dict()
    if isinstance(v, Enum):
        return v.value
    if isinstance(v, tuple):
        return [json_value(x) for x in v]
    return v


class Params:
    """Base of the declared parameter classes (frozen dataclasses; see the module)."""

    #: what a message calls a parameter of this class ("interface parameter" ...)
    PREFIX = ""
    #: the parameter class's name in "unknown ... parameter" messages
    KIND = "parameter"

    def __post_init__(self):
        for f, spec in params_of(type(self)):
            name = f"{self.PREFIX} {f.name}" if self.PREFIX else f.name
            object.__setattr__(self, f.name, spec.check(getattr(self, f.name), name, self))
        self._check()

    def _check(self):
        """Checks of several fields together (after each field's own)."""

    def _omitted(self):
        """Fields the JSON form leaves out (at their defaults, for older readers)."""
        return ()

    def to_dict(self):
        skip = set(self._omitted())
        return {f.name: json_value(getattr(self, f.name)) for f in fields(self) if f.name not in skip}

    @classmethod
    def from_dict(cls, d):
        d = known_fields(cls, d, cls.KIND)
        out = {}
        for f in fields(cls):
            if f.name not in d:
                continue
            v = d[f.name]
            sub = getattr(f.metadata.get("param", Spec(None, "")).check, "nested", None)
            if sub is not None and isinstance(v, dict):
                v = sub.from_dict(v)
            elif isinstance(v, list):
                v = tuple(v)
            out[f.name] = v
        return cls(**out)

    @classmethod
    def default_of(cls, name):
        """The declared default of field ``name``."""
        f = next(f for f in fields(cls) if f.name == name)
        return f.default_factory() if f.default is MISSING else f.default
