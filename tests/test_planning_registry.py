"""The planner registry: names from entry points, module:function names, and option variants."""

import functools

import pytest

import scenarios
from scenarios import get_planner, planner_names


def test_registered_planners_are_listed_and_load():
    names = planner_names()
    for name in ("wsplan", "prm", "prmstar", "rrt", "rrtconnect", "rrtstar", "bitstar"):
        assert name in names
        assert callable(get_planner(name))


def test_module_function_names_load():
    assert get_planner("scenarios.planning:finalize") is scenarios.finalize


def test_variant_fixes_options_and_parses_json_values():
    p = get_planner("prm+max_samples=4000+simplify=false+log_level=warn")
    assert isinstance(p, functools.partial)
    assert p.func is get_planner("prm")
    assert p.keywords == {"max_samples": 4000, "simplify": False, "log_level": "warn"}


def test_variant_options_are_checked_before_planning():
    with pytest.raises(scenarios.OptionError, match="nosuch"):
        get_planner("rrt+nosuch=1")
    with pytest.raises(scenarios.OptionError, match="max_samples"):
        get_planner("rrt+max_samples=10")


@pytest.mark.parametrize("name", ["nosuch", "prm+max_samples", "prm+=3", "nosuch+a=1", "no.such.module:fn"])
def test_unknown_or_malformed_names_raise_keyerror(name):
    with pytest.raises(KeyError):
        get_planner(name)


def test_dotted_variant_keys_set_fields_of_nested_options():
    p = get_planner("wsplan+coordination.alpha_decay=1+trail.rank_corridors=false+trail.realize_pools=false")
    assert p.keywords == {"coordination": {"alpha_decay": 1},
                          "trail": {"rank_corridors": False, "realize_pools": False}}
    with pytest.raises(scenarios.OptionError, match="coordination.nosuch"):
        get_planner("wsplan+coordination.nosuch=1")
    with pytest.raises(KeyError, match="both whole and by field"):
        get_planner('wsplan+trail=1+trail.radii=[1]')
