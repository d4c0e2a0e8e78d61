"""How one human parameter is declared: its field's metadata (docs/design.md, "The human model").

A field of :class:`~human_models.params.HumanParams` is made with :func:`param`, which puts a
:class:`ParamSpec` in the field's metadata: the help text, the sweep-id abbreviation, the :class:`Rule`
its values obey (range or choices), and whether run ids written before the field existed hold it. The
``train`` and ``rollout`` flags (``--`` + the name with dashes), the sweep ids' abbreviations, the
fields left out of a sweep's config at their default, and :meth:`HumanParams.check` are all generated
from these specs (:func:`param_specs`); a field without one is refused when the class is read.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol

from runlog.checks import check_choice, check_count, check_probability, check_real

_KEY = "human_param"


class Rule(Protocol):
    """What a parameter's values may be: ``check`` raises a ValueError naming ``name`` and a bad value;
    ``flag_kwargs`` are the ``argparse.add_argument`` keywords that parse one from the command line."""

    def check(self, name: str, value: Any) -> None: ...

    def flag_kwargs(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class Count:
    """An integer ≥ ``minimum``."""

    minimum: int

    def check(self, name: str, value: Any) -> None:
        check_count(name, value, self.minimum)

    def flag_kwargs(self) -> dict[str, Any]:
        return {"type": int}


@dataclass(frozen=True)
class Probability:
    """A real number in [0, 1]."""

    def check(self, name: str, value: Any) -> None:
        check_probability(name, value)

    def flag_kwargs(self) -> dict[str, Any]:
        return {"type": float}


@dataclass(frozen=True)
class Real:
    """A finite real number ≥ ``minimum`` (> with ``strict``)."""

    minimum: float
    strict: bool = False

    def check(self, name: str, value: Any) -> None:
        check_real(name, value, self.minimum, strict=self.strict)

    def flag_kwargs(self) -> dict[str, Any]:
        return {"type": float}


@dataclass(frozen=True)
class Choice:
    """One of ``choices``; with ``empty``, also "" or None (nothing chosen)."""

    choices: tuple[str, ...]
    empty: bool = False

    def check(self, name: str, value: Any) -> None:
        if not self.empty:
            check_choice(name, value, self.choices)
        elif value not in ("", None, *self.choices):
            raise ValueError(f"{name} must be one of {', '.join(self.choices)} or empty, got {value!r}")

    def flag_kwargs(self) -> dict[str, Any]:
        return {"choices": list(self.choices)}


@dataclass(frozen=True)
class Flag:
    """True or False; the command line's flag sets it (absent: the config's value)."""

    def check(self, name: str, value: Any) -> None:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")

    def flag_kwargs(self) -> dict[str, Any]:
        return {"action": "store_true", "default": None}


@dataclass(frozen=True)
class ParamSpec:
    """One human parameter, declared once.

    Attributes:
        name: the field (and ``[human]`` key) name.
        default: the field's default; None means "not set" (the rule is not applied to None).
        help: the flag's help; " (default X)" is appended for a default other than None, "" and False.
        abbrev: the parameter's prefix in a sweep's run ids (``eps0.1``).
        rule: the values it takes.
        in_old_ids: True for the parameters run ids held before the imperfections were added (issue #30);
            any other stays out of a sweep's config and id while at its default, so old ids do not change.
    """

    name: str
    default: Any
    help: str
    abbrev: str
    rule: Rule
    in_old_ids: bool = False

    @property
    def flag(self) -> str:
        """The command-line flag: ``--release-after`` for ``release_after``."""
        return "--" + self.name.replace("_", "-")

    @property
    def help_text(self) -> str:
        """The flag's help, with the default said."""
        if self.default is None or self.default == "" or self.default is False:
            return self.help
        shown = format(self.default, "g") if isinstance(self.default, float) else str(self.default)
        return f"{self.help} (default {shown})"

    def flag_kwargs(self) -> dict[str, Any]:
        """The ``argparse.add_argument`` keywords of :attr:`flag` (default None: the config's value)."""
        return {"help": self.help_text, **self.rule.flag_kwargs()}

    def check(self, value: Any, prefix: str = "") -> None:
        """Raise a ValueError naming ``prefix + name`` unless ``value`` obeys the rule (None passes where
        None is the default)."""
        if value is None and self.default is None:
            return
        self.rule.check(prefix + self.name, value)


def param(default: Any, *, help: str, abbrev: str, rule: Rule, in_old_ids: bool = False) -> Any:
    """A dataclass field with ``default`` whose metadata is its :class:`ParamSpec`."""
    spec = {"help": help, "abbrev": abbrev, "rule": rule, "in_old_ids": in_old_ids}
    return dataclasses.field(default=default, metadata={_KEY: spec})


def param_specs(cls: type) -> tuple[ParamSpec, ...]:
    """The :class:`ParamSpec` of every field of the dataclass ``cls``, in order; a TypeError names a field
    made without :func:`param` (a parameter must be declared whole)."""
    specs = []
    for f in dataclasses.fields(cls):
        if _KEY not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with human_models.param_spec.param() "
                            "(help, sweep abbreviation, rule)")
        specs.append(ParamSpec(f.name, f.default, **f.metadata[_KEY]))
    return tuple(specs)


__all__ = ["Choice", "Count", "Flag", "ParamSpec", "Probability", "Real", "Rule", "param", "param_specs"]
