"""The package's ``dataclass`` decorator: standard dataclasses whose methods are closures.

The standard library's :func:`dataclasses.dataclass` writes the source of ``__init__``,
``__repr__``, ``__eq__``, ``__hash__``, ``__setattr__`` and ``__delattr__`` for every class and
compiles it with ``exec``. On Python 3.11 that costs about 1.2-2.5 ms a class on this project's
machine (0.8 ms on 3.13), and the package defines a few hundred of them: before this module,
81 classes made 100 ms of a 300 ms ``circuitlab ac`` run, and the 10 that a circuit with
diodes and op-amps adds made 15 ms of the 19 ms it spent importing more than a linear one.

:func:`dataclass` keeps the standard library for what is hard to get right (collecting the
fields, their defaults, ``field()`` options, ``ClassVar``, inheritance) by calling it with
``init=False, repr=False, eq=False``, which compiles nothing, and then adds the same methods as
the standard ones, built from closures over the field names. The result is a real dataclass:
:func:`dataclasses.fields`, :func:`dataclasses.replace`, :func:`dataclasses.asdict`,
:func:`dataclasses.is_dataclass`, pickling and copying work as before. Creating a class costs
0.12-0.15 ms, and an instance as much as before (1.2-1.5 us for eight positional fields).

Only the options this package uses are offered: ``frozen`` and ``eq``; ``__dataclass_params__``
records them, so a class made by :func:`dataclasses.dataclass` may inherit from one made here.
"""

from __future__ import annotations

import dataclasses
import inspect
import operator
import reprlib
import threading
from collections.abc import Callable
from typing import Any, TypeVar, dataclass_transform, overload

__all__ = ["dataclass"]

_Class = TypeVar("_Class", bound=type)
_MISSING = dataclasses.MISSING
_REQUIRED = object()  # a field not given yet in ``__init__``


@overload
def dataclass(cls: _Class, /) -> _Class: ...


@overload
def dataclass(*, frozen: bool = False, eq: bool = True) -> Callable[[_Class], _Class]: ...


@dataclass_transform(field_specifiers=(dataclasses.field, dataclasses.Field))
def dataclass(cls: Any = None, /, *, frozen: bool = False, eq: bool = True) -> Any:
    """Make ``cls`` a dataclass, as :func:`dataclasses.dataclass` with the same options would.

    Parameters
    ----------
    cls
        The class, when used as ``@dataclass`` without arguments.
    frozen
        Assigning or deleting a field raises :class:`dataclasses.FrozenInstanceError`; with
        ``eq`` the instances hash by their fields.
    eq
        Instances of the same class compare equal when their compared fields are equal.

    Returns
    -------
    type or callable
        The class itself, with its methods added, or the decorator.

    Examples
    --------
    >>> @dataclass(frozen=True)
    ... class Point:
    ...     x: float
    ...     y: float = 0.0
    >>> Point(1.0)
    Point(x=1.0, y=0.0)
    >>> Point(1.0) == Point(x=1.0, y=0.0), hash(Point(1.0)) == hash(Point(1.0, 0.0))
    (True, True)
    >>> dataclasses.replace(Point(1.0), y=2.0)
    Point(x=1.0, y=2.0)
    """

    def wrap(klass: type) -> type:
        return _process(klass, frozen=frozen, eq=eq)

    return wrap if cls is None else wrap(cls)


class _Parameters:
    """``__dataclass_params__`` of a class made here: the options it was made with.

    The standard library reads ``frozen`` of the bases when it makes a subclass. While this
    module's field pass runs (``init=False, repr=False, eq=False, frozen=False``), ``frozen``
    reads False, so that the pass accepts a frozen base; this module checks the real values.
    """

    init = repr = True
    order = unsafe_hash = False

    def __init__(self, frozen: bool, eq: bool) -> None:
        self._frozen = frozen
        self.eq = eq

    @property
    def frozen(self) -> bool:
        return self._frozen and not getattr(_field_pass, "running", False)

    def __repr__(self) -> str:
        return f"_Parameters(frozen={self._frozen!r}, eq={self.eq!r})"


_field_pass = threading.local()


def _process(cls: type, *, frozen: bool, eq: bool) -> type:
    bases = [base for base in cls.__mro__[1:] if "__dataclass_fields__" in base.__dict__]
    if bases:
        frozen_base = any(base.__dataclass_params__.frozen for base in bases)  # type: ignore[attr-defined]
        if frozen_base and not frozen:
            raise TypeError("cannot inherit non-frozen dataclass from a frozen one")
        if frozen and not frozen_base:
            raise TypeError("cannot inherit frozen dataclass from a non-frozen one")
    undocumented = not cls.__dict__.get("__doc__")
    if undocumented:  # else the field pass reads a signature for a docstring: object's, slowly
        cls.__doc__ = "-"
    # a frozen base made by the standard library: its field pass must be frozen too (and then
    # compiles __setattr__ and __delattr__ itself)
    standard_frozen = frozen and any(not isinstance(base.__dataclass_params__, _Parameters)  # type: ignore[attr-defined]
                                     for base in bases)
    _field_pass.running = True
    try:
        dataclasses.dataclass(cls, init=False, repr=False, eq=False, frozen=standard_frozen)
    finally:
        _field_pass.running = False
    cls.__dataclass_params__ = _Parameters(frozen, eq)  # type: ignore[attr-defined]
    pseudo = [name for name, item in cls.__dataclass_fields__.items()  # type: ignore[attr-defined]
              if item._field_type is dataclasses._FIELD_INITVAR]  # type: ignore[attr-defined]
    if pseudo:  # __init__ would not take them: refuse rather than build a class that cannot be made
        raise TypeError(f"{cls.__qualname__}: InitVar fields ({', '.join(pseudo)}) are not supported "
                        "by circuitlab.data_classes.dataclass")
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    own = cls.__dict__
    if "__init__" not in own:
        _set(cls, "__init__", _init(cls, fields, frozen))
    if "__repr__" not in own:
        _set(cls, "__repr__", _repr(fields))
    if eq and "__eq__" not in own:
        _set(cls, "__eq__", _eq(fields))
    class_hash = own.get("__hash__", _MISSING)
    explicit_hash = not (class_hash is _MISSING or (class_hash is None and "__eq__" in own))
    if eq and not explicit_hash:
        cls.__hash__ = _hash(fields) if frozen else None  # type: ignore[assignment,method-assign]
    if frozen and not standard_frozen:
        for name in ("__setattr__", "__delattr__"):
            if name in own:
                raise TypeError(f"Cannot overwrite attribute {name} in class {cls.__name__}")
        _set(cls, "__setattr__", _frozen_setattr(cls, fields))
        _set(cls, "__delattr__", _frozen_delattr(cls, fields))
    if "__match_args__" not in own:
        cls.__match_args__ = tuple(f.name for f in fields if f.init and not f.kw_only)  # type: ignore[attr-defined]
    if undocumented:
        cls.__doc__ = cls.__name__ + str(inspect.signature(cls)).replace(" -> None", "")
    return cls


def _set(cls: type, name: str, function: Callable[..., Any]) -> None:
    function.__qualname__ = f"{cls.__qualname__}.{name}"
    setattr(cls, name, function)


def _init(cls: type, fields: tuple[dataclasses.Field, ...], frozen: bool) -> Callable[..., None]:
    taken = [f for f in fields if f.init]
    names = tuple(f.name for f in taken)  # field order, in which they are set
    positional = tuple(f.name for f in taken if not f.kw_only)
    known = frozenset(names)
    count = len(positional)
    fast = count == len(names)  # no keyword-only field: all given by position is the fast path
    defaults = {f.name: f.default for f in taken if f.default is not _MISSING}
    factories = {f.name: f.default_factory for f in taken if f.default_factory is not _MISSING}
    late = tuple((f.name, f.default_factory) for f in fields
                 if not f.init and f.default_factory is not _MISSING)
    post_init = hasattr(cls, "__post_init__")
    # a field that is also a data descriptor (a property of a base) must be set through it
    direct = (frozen or cls.__setattr__ is object.__setattr__) and not any(
        hasattr(inspect.getattr_static(cls, name, None), "__set__") for name in names)
    assign = object.__setattr__ if frozen else setattr
    title = f"{cls.__qualname__}.__init__()"

    template = {name: defaults.get(name, _REQUIRED) for name in names}
    unset = tuple(name for name in names if name not in defaults)  # required or from a factory

    def fill(values: dict[str, Any], args: tuple[Any, ...], keywords: dict[str, Any]) -> dict[str, Any]:
        """``values`` with the fields of a call that does not give each one by position."""
        if len(args) > count:
            raise TypeError(f"{title} takes {count + 1} positional arguments but "
                            f"{len(args) + 1} were given")
        values.update(template)
        values.update(zip(positional, args))
        if keywords:
            if not keywords.keys() <= known:
                unexpected = next(key for key in keywords if key not in known)
                raise TypeError(f"{title} got an unexpected keyword argument {unexpected!r}")
            if args and not keywords.keys().isdisjoint(positional[:len(args)]):
                repeated = next(key for key in keywords if key in positional[:len(args)])
                raise TypeError(f"{title} got multiple values for argument {repeated!r}")
            values.update(keywords)
        missing = []
        for name in unset:
            if values[name] is _REQUIRED:
                if name in factories:
                    values[name] = factories[name]()
                else:
                    missing.append(name)
        if missing:
            listed = ", ".join(repr(name) for name in missing)
            raise TypeError(f"{title} missing {len(missing)} required argument"
                            f"{'s' if len(missing) > 1 else ''}: {listed}")
        return values

    def __init__(self: Any, *args: Any, **keywords: Any) -> None:
        if direct:
            if fast and len(args) == count and not keywords:
                self.__dict__.update(zip(names, args))
            else:
                fill(self.__dict__, args, keywords)
        else:
            values = zip(names, args) if fast and len(args) == count and not keywords else \
                fill({}, args, keywords).items()
            for name, value in values:
                assign(self, name, value)
        for name, factory in late:
            assign(self, name, factory())
        if post_init:
            self.__post_init__()

    __init__.__signature__ = _signature(taken, defaults, factories)  # type: ignore[attr-defined]
    return __init__


def _signature(taken: list[dataclasses.Field], defaults: dict[str, Any],
               factories: dict[str, Any]) -> inspect.Signature:
    """The signature of ``__init__``, as the standard library's would read."""
    parameters = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    defaulted = None
    for keyword_only in (False, True):
        kind = inspect.Parameter.KEYWORD_ONLY if keyword_only else inspect.Parameter.POSITIONAL_OR_KEYWORD
        for item in taken:
            if bool(item.kw_only) != keyword_only:
                continue
            if item.name in defaults or item.name in factories:
                default = defaults[item.name] if item.name in defaults else _Factory()
                parameters.append(inspect.Parameter(item.name, kind, default=default,
                                                    annotation=item.type))
                defaulted = item.name
            elif defaulted is not None and not keyword_only:
                raise TypeError(f"non-default argument {item.name!r} follows default argument")
            else:
                parameters.append(inspect.Parameter(item.name, kind, annotation=item.type))
    return inspect.Signature(parameters, return_annotation=None)


class _Factory:
    """How a field with a ``default_factory`` shows in the signature."""

    def __repr__(self) -> str:
        return "<factory>"


def _getter(names: tuple[str, ...]) -> Callable[[Any], tuple[Any, ...]]:
    if not names:
        return lambda instance: ()
    if len(names) == 1:
        get = operator.attrgetter(names[0])
        return lambda instance: (get(instance),)
    return operator.attrgetter(*names)


def _repr(fields: tuple[dataclasses.Field, ...]) -> Callable[[Any], str]:
    names = tuple(f.name for f in fields if f.repr)

    @reprlib.recursive_repr()
    def __repr__(self: Any) -> str:
        shown = ", ".join(f"{name}={getattr(self, name)!r}" for name in names)
        return f"{self.__class__.__qualname__}({shown})"

    return __repr__


def _eq(fields: tuple[dataclasses.Field, ...]) -> Callable[[Any, Any], Any]:
    values = _getter(tuple(f.name for f in fields if f.compare))

    def __eq__(self: Any, other: Any) -> Any:
        if other.__class__ is self.__class__:
            return values(self) == values(other)
        return NotImplemented

    return __eq__


def _hash(fields: tuple[dataclasses.Field, ...]) -> Callable[[Any], int]:
    values = _getter(tuple(f.name for f in fields
                           if (f.compare if f.hash is None else f.hash)))

    def __hash__(self: Any) -> int:
        return hash(values(self))

    return __hash__


def _frozen_setattr(cls: type, fields: tuple[dataclasses.Field, ...]) -> Callable[..., None]:
    names = frozenset(f.name for f in fields)

    def __setattr__(self: Any, name: str, value: Any) -> None:
        if type(self) is cls or name in names:
            raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")
        super(cls, self).__setattr__(name, value)

    return __setattr__


def _frozen_delattr(cls: type, fields: tuple[dataclasses.Field, ...]) -> Callable[..., None]:
    names = frozenset(f.name for f in fields)

    def __delattr__(self: Any, name: str) -> None:
        if type(self) is cls or name in names:
            raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")
        super(cls, self).__delattr__(name)

    return __delattr__
