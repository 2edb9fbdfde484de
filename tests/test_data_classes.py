"""The package's ``dataclass`` against the standard library's, class by class."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import pickle
from dataclasses import FrozenInstanceError, field

import pytest

from circuitlab.data_classes import dataclass

OPTIONS = [{}, {"frozen": True}, {"frozen": True, "eq": False}, {"eq": False}]


def both(options: dict, body: str, bases: str = "") -> tuple[type, type]:
    """The same class body made by the standard library's decorator and by ours."""
    made = []
    for decorator in (dataclasses.dataclass, dataclass):
        namespace = {"field": field, "decorator": decorator, "options": options, "dataclasses": dataclasses,
                     "ClassVar": __import__("typing").ClassVar, **BASES}
        exec(f"@decorator(**options)\nclass Made{bases}:\n{body}", namespace)  # noqa: S102 - test source
        made.append(namespace["Made"])
    return made[0], made[1]


BASES: dict = {}

BODIES = {
    "plain": "    x: int\n    y: float = 2.5\n    name: str = 'n'\n",
    "factory": "    x: int\n    items: list = field(default_factory=list)\n",
    "hidden": "    x: int\n    cache: dict = field(default_factory=dict, repr=False, compare=False)\n",
    "late": "    x: int\n    note: str = field(default='late', init=False)\n"
            "    bag: list = field(default_factory=list, init=False)\n",
    "classvar": "    kind: ClassVar[str] = 'K'\n    x: int = 0\n",
    "empty": "    pass\n",
    "hash_only": "    x: int\n    y: int = field(default=0, hash=False)\n",
    "keyword_only": "    x: int\n    ref: str = field(default='r', kw_only=True)\n"
                    "    must: int = field(kw_only=True, default=4)\n    z: float = 1.0\n",
}


@pytest.mark.parametrize("options", OPTIONS, ids=str)
@pytest.mark.parametrize("body", sorted(BODIES))
def test_same_behaviour_as_the_standard_library(options: dict, body: str) -> None:
    standard, ours = both(options, BODIES[body])
    needed = [p for p in inspect.signature(standard).parameters.values()
              if p.default is inspect.Parameter.empty]
    args = tuple(range(1, len(needed) + 1))
    a, b = standard(*args), ours(*args)
    assert repr(a) == repr(b)
    assert str(inspect.signature(standard)) == str(inspect.signature(ours))
    assert [f.name for f in dataclasses.fields(standard)] == [f.name for f in dataclasses.fields(ours)]
    assert vars(a) == vars(b)
    assert dataclasses.is_dataclass(ours) and dataclasses.asdict(a) == dataclasses.asdict(b)
    assert (a == standard(*args)) == (b == ours(*args))
    assert (b == ours(*args)) is (options.get("eq", True))
    assert (b != ours(*args)) is (not options.get("eq", True))
    assert ours.__hash__ is None if standard.__hash__ is None else ours.__hash__ is not None
    if ours.__hash__ is not None and options.get("eq", True):
        try:
            expected = hash(a)
        except TypeError:  # a list field: unhashable in both
            with pytest.raises(TypeError, match="unhashable"):
                hash(b)
        else:
            assert hash(b) == hash(ours(*args)) == expected
    assert b.__eq__(object()) is NotImplemented or not options.get("eq", True)
    ours.__module__ = __name__
    globals()["Made"] = ours  # where pickle looks the class up
    try:
        restored = pickle.loads(pickle.dumps(b))
    finally:
        del globals()["Made"]
    assert vars(restored) == vars(b) and type(restored) is ours
    assert vars(copy.deepcopy(b)) == vars(b)
    changes = {p: 7 for p in inspect.signature(ours).parameters if p != "self"}
    assert vars(dataclasses.replace(a, **changes)) == vars(dataclasses.replace(b, **changes))
    assert ours.__match_args__ == standard.__match_args__
    assert ours.__doc__ == standard.__doc__
    name = next(iter(vars(b)), "x")
    if options.get("frozen"):
        with pytest.raises(FrozenInstanceError, match="cannot assign to field"):
            setattr(b, name, 0)
        with pytest.raises(FrozenInstanceError, match="cannot delete field"):
            delattr(b, name)
    else:
        setattr(b, name, 99)
        assert getattr(b, name) == 99


def test_keyword_and_mixed_calls_and_their_errors() -> None:
    standard, ours = both({"frozen": True}, BODIES["plain"])
    assert vars(ours(y=1.0, x=3)) == vars(standard(y=1.0, x=3))
    assert vars(ours(3, name="m")) == vars(standard(3, name="m"))
    for args, keywords, message in [((), {}, r"missing 1 required argument: 'x'"),
                                    ((1, 2, 3, 4), {}, "takes 4 positional arguments but 5"),
                                    ((1,), {"x": 2}, "multiple values for argument 'x'"),
                                    ((1,), {"z": 2}, "unexpected keyword argument 'z'")]:
        with pytest.raises(TypeError):
            standard(*args, **keywords)
        with pytest.raises(TypeError, match=message):
            ours(*args, **keywords)


def test_keyword_only_fields_come_after_the_positional_ones() -> None:
    standard, ours = both({"frozen": True}, "    x: int\n    ref: str = field(kw_only=True)\n    y: int = 2\n")
    assert str(inspect.signature(ours)) == str(inspect.signature(standard)) == "(x: 'int', y: 'int' = 2, *, ref: 'str') -> None"
    assert repr(ours(1, 3, ref="a")) == repr(standard(1, 3, ref="a")) == "Made(x=1, ref='a', y=3)"
    assert ours.__match_args__ == standard.__match_args__ == ("x", "y")
    with pytest.raises(TypeError, match="missing 1 required argument: 'ref'"):
        ours(1, 3)
    with pytest.raises(TypeError, match="takes 3 positional arguments but 4"):
        ours(1, 3, "a")


def test_default_factories_give_each_instance_its_own_value() -> None:
    _, ours = both({}, BODIES["factory"])
    first, second = ours(1), ours(2)
    first.items.append(5)
    assert second.items == [] and first.items == [5]
    _, late = both({"frozen": True}, BODIES["late"])
    assert late(1).bag is not late(1).bag and late(1).note == "late"


def test_post_init_runs_after_the_fields_are_set() -> None:
    body = ("    x: int\n    y: int = 0\n    def __post_init__(self):\n"
            "        object.__setattr__(self, 'y', self.x * 2)\n")
    standard, ours = both({"frozen": True}, body)
    assert ours(4).y == standard(4).y == 8


def test_methods_of_the_class_itself_are_kept() -> None:
    body = ("    x: int\n    def __repr__(self):\n        return 'mine'\n"
            "    def __eq__(self, other):\n        return True\n    def __hash__(self):\n        return 3\n")
    standard, ours = both({"frozen": True}, body)
    assert repr(ours(1)) == "mine" and ours(1) == 5 and hash(ours(1)) == 3 == hash(standard(1))
    own_init = "    x: int = 0\n    def __init__(self, value):\n        object.__setattr__(self, 'x', value + 1)\n"
    _, ours = both({"frozen": True}, own_init)
    assert ours(1).x == 2
    eq_only = "    x: int\n    def __eq__(self, other):\n        return True\n"
    standard, ours = both({}, eq_only)
    assert standard.__hash__ is None and ours.__hash__ is None


def test_inheritance_adds_fields_after_the_base_ones() -> None:
    base_standard, base_ours = both({"frozen": True}, "    x: int\n    y: int = 1\n")
    BASES.update(BaseStandard=base_standard, BaseOurs=base_ours)
    try:
        namespace = {"field": field, **BASES}
        exec("@dataclasses_dataclass(frozen=True)\nclass S(BaseStandard):\n    z: int = 2\n",
             {**namespace, "dataclasses_dataclass": dataclasses.dataclass}, namespace)
        exec("@ours(frozen=True)\nclass O(BaseOurs):\n    z: int = 2\n", {**namespace, "ours": dataclass},
             namespace)
        standard, ours = namespace["S"], namespace["O"]
        assert repr(ours(5)).replace("O(", "S(") == repr(standard(5))
        assert str(inspect.signature(ours)) == str(inspect.signature(standard))
        assert ours(5) != base_ours(5, 1) and ours(5) == ours(5, 1, 2)
        with pytest.raises(TypeError, match="non-frozen dataclass from a frozen one"):
            dataclass(type("Thawed", (base_ours,), {"__annotations__": {"w": int}, "w": 0}))
    finally:
        BASES.clear()


def test_a_required_field_after_a_default_is_refused_as_the_standard_library_does() -> None:
    for decorator in (dataclasses.dataclass, dataclass):
        with pytest.raises(TypeError, match="non-default argument 'y' follows default argument"):
            decorator(type("Bad", (), {"__annotations__": {"x": int, "y": int}, "x": 0}))


def test_a_field_that_is_a_property_of_a_base_is_set_through_it() -> None:
    class Base:
        seen: list = []

        @property
        def x(self) -> int:
            return self.__dict__["_x"]

        @x.setter
        def x(self, value: int) -> None:
            Base.seen.append(value)
            self.__dict__["_x"] = value

    made = dataclass(type("Made", (Base,), {"__annotations__": {"x": int}}))
    assert made(4).x == 4 and Base.seen == [4]


def test_class_creation_compiles_no_source(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    original = dataclasses._create_fn  # type: ignore[attr-defined]
    monkeypatch.setattr(dataclasses, "_create_fn", lambda *a, **k: calls.append(a) or original(*a, **k))
    dataclass(frozen=True)(type("Point", (), {"__annotations__": {"x": float, "y": float}}))
    assert calls == []


def test_classes_of_either_decorator_inherit_from_each_other() -> None:
    ours = dataclass(frozen=True)(type("Ours", (), {"__annotations__": {"x": int}}))
    standard = dataclasses.dataclass(frozen=True)(type("Standard", (ours,), {"__annotations__": {"y": int}, "y": 2}))
    assert repr(standard(1)) == "Standard(x=1, y=2)" and standard(1) == standard(1, 2)
    with pytest.raises(FrozenInstanceError):
        standard(1).x = 3  # type: ignore[misc]
    again = dataclass(frozen=True)(type("Again", (standard,), {"__annotations__": {"z": int}, "z": 3}))
    assert repr(again(1)) == "Again(x=1, y=2, z=3)"
    with pytest.raises(FrozenInstanceError):
        again(1).z = 4  # type: ignore[misc]
    with pytest.raises(TypeError, match="non-frozen dataclass from a frozen one"):
        dataclasses.dataclass(type("Thawed", (ours,), {"__annotations__": {"w": int}, "w": 0}))
    assert ours.__dataclass_params__.frozen and not dataclass(type("Loose", (), {})).__dataclass_params__.frozen


def test_a_kw_only_marker_and_an_unsupported_init_var() -> None:
    made = []
    for decorator in (dataclasses.dataclass, dataclass):
        @decorator(frozen=True)
        class Marked:
            x: int
            _: dataclasses.KW_ONLY
            y: int = 3
        made.append(Marked)
    standard, ours = made
    assert str(inspect.signature(ours)) == str(inspect.signature(standard)) == "(x: 'int', *, y: 'int' = 3) -> None"
    assert vars(ours(1, y=5)) == vars(standard(1, y=5)) == {"x": 1, "y": 5}
    with pytest.raises(TypeError, match="InitVar fields \\(scale\\) are not supported"):
        dataclass(type("Scaled", (), {"__annotations__": {"x": int, "scale": dataclasses.InitVar[int]}}))
