"""Config I/O: to_dict/from_dict, TOML/JSON files, load(save(c)) == c, errors naming the field."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.controller.config import ContactReleaseConfig, ControllerConfig, CooperativeConfig
from wbc.controller.config_io import dumps_toml, load_config, save_config

positive = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False, allow_infinity=False)
non_negative = st.floats(min_value=0.0, max_value=1e6, allow_nan=False, allow_infinity=False)


def per_axis(values: st.SearchStrategy[float]) -> st.SearchStrategy[object]:
    return st.one_of(values, st.tuples(values, values), st.tuples(values, values, values))


@st.composite
def configs(draw: st.DrawFn) -> ControllerConfig:
    lo = draw(non_negative)
    k_min = draw(st.floats(min_value=1.0, max_value=1e3))
    k_max = k_min * draw(st.floats(min_value=1.5, max_value=100.0))
    cooperative = CooperativeConfig(
        nominal_damping=draw(per_axis(non_negative)),
        min_damping=lo,
        max_damping=lo + draw(non_negative),
        intention_gain=draw(per_axis(non_negative)),
        stability=draw(st.booleans()),
        per_axis_switch=draw(st.booleans()),
        human_stiffness_min=k_min,
        human_stiffness_max=k_max,
        human_stiffness_initial=k_min,
        stiffness_forgetting=draw(st.floats(min_value=0.5, max_value=1.0)),
        delay_samples=draw(st.integers(min_value=0, max_value=5)),
    )
    options = draw(
        st.dictionaries(
            st.sampled_from(["max_iter", "eps_abs", "verbose", "name"]),
            st.one_of(
                st.integers(0, 10**6),
                positive,
                st.booleans(),
                st.text(st.characters(exclude_categories=("Cs",)), max_size=8),
            ),
            max_size=3,
        )
    )
    return ControllerConfig(
        period=draw(positive),
        method=draw(st.sampled_from(["kkt", "paper", "osqp", "qpsolvers:daqp"])),
        priority=draw(st.sampled_from(["safety", "task"])),
        solver_options=options,
        regularization=draw(st.one_of(st.none(), non_negative)),
        mass=draw(per_axis(positive)),
        inertia=draw(positive),
        discretization=draw(st.sampled_from(["zoh", "euler"])),
        v_max=draw(positive),
        contact_mass=draw(per_axis(positive)),
        contact_damping=draw(per_axis(non_negative)),
        react_to_contacts=draw(st.booleans()),
        cooperative=cooperative,
        contact_release=ContactReleaseConfig(hold_time=draw(non_negative)),
    )


@settings(max_examples=150, derandomize=True, deadline=None)
@given(configs(), st.sampled_from([".toml", ".json"]))
def test_load_of_save_is_the_same_config(tmp_path_factory, config, suffix):
    path = tmp_path_factory.mktemp("cfg") / f"c{suffix}"
    assert load_config(save_config(config, path)) == config
    assert ControllerConfig.from_dict(config.to_dict()) == config
    # The dict form is plain data: JSON-serialisable as it is.
    assert ControllerConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config


def test_lists_arrays_and_nested_dicts_are_accepted():
    config = ControllerConfig(
        mass=[4.0, 6.0],
        contact_damping=np.array([100.0, 300.0]),
        cooperative={"min_damping": [1, 2], "max_damping": 50},
    )
    assert config.mass == (4.0, 6.0) and config.contact_damping == (100.0, 300.0)
    assert config.cooperative.min_damping == (1.0, 2.0)
    assert isinstance(config.cooperative, CooperativeConfig)
    assert config == ControllerConfig(
        mass=(4.0, 6.0),
        contact_damping=(100.0, 300.0),
        cooperative=CooperativeConfig(min_damping=(1.0, 2.0), max_damping=50.0),
    )


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"period": "0.001"}, "period must be a number, got the string '0.001'"),
        ({"mass": [5.0, "x"]}, r"mass\[1\] must be a number"),
        ({"mass": []}, "mass must not be empty"),
        ({"react_to_contacts": 1}, "react_to_contacts must be true or false"),
        ({"cooperative": {"delay_samples": 1.5}}, "cooperative.delay_samples must be an integer"),
        (
            {"cooperative": {"min_damping": 50.0, "max_damping": 10.0}},
            "cooperative.min_damping must be ≤ max_damping",
        ),
        ({"cooperative": 3}, "cooperative must be a CooperativeConfig or a dict"),
        ({"peroid": 0.001}, "unknown field peroid"),
        ({"contact_release": {"hold": 1.0}}, "unknown field contact_release.hold"),
        ({"v_max": -1.0}, "v_max must be > 0"),
        ({"solver_options": [1, 2]}, "solver_options must be a table"),
    ],
)
def test_bad_values_name_the_field(data, message):
    with pytest.raises(ValueError, match=message):
        ControllerConfig.from_dict(data)


def test_a_file_holds_only_what_differs_from_the_defaults(tmp_path: Path):
    path = tmp_path / "robot.toml"
    path.write_text('method = "osqp"\nmass = [4.0, 6.0]\n\n[cooperative]\nmin_damping = 2\n')
    config = wbc.load_config(path)
    assert config == ControllerConfig(
        method="osqp", mass=(4.0, 6.0), cooperative=CooperativeConfig(min_damping=2.0)
    )


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("bad.toml", "period = = 1", "bad.toml: not valid TOML"),
        ("bad.json", "{period: 1}", "bad.json: not valid JSON"),
        ("bad.toml", 'period = "0.001"', "bad.toml: period must be a number"),
        ("bad.toml", "[cooperative]\nfoo = 1", "bad.toml: unknown field cooperative.foo"),
        ("bad.json", "[1, 2]", "bad.json: ControllerConfig must be a table"),
        ("bad.ini", "", "must end in .toml, .json"),
    ],
)
def test_invalid_files_are_clear_errors(tmp_path: Path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load_config(path)


def test_written_toml_is_read_by_tomllib_with_the_same_bits():
    config = ControllerConfig(period=0.1 + 0.2, mass=(1 / 3, 2 / 3), method='we"ird\\name')
    data = tomllib.loads(dumps_toml(config.to_dict()))
    assert data["period"] == 0.1 + 0.2 and data["mass"] == [1 / 3, 2 / 3]
    assert data["method"] == 'we"ird\\name'
    assert "regularization" not in data  # None: left out, read back as the default None
    odd = ControllerConfig(solver_options={"name": "a\x7fb\x00c\n\u00e9\U0001f600"})
    assert tomllib.loads(dumps_toml(odd.to_dict()))["solver_options"] == odd.solver_options
    with pytest.raises(ValueError, match="surrogate"):
        dumps_toml(ControllerConfig(solver_options={"name": "\ud800"}).to_dict())


def test_yaml_files_load_when_pyyaml_is_installed(tmp_path: Path):
    pytest.importorskip("yaml")
    path = tmp_path / "gains.yaml"
    path.write_text("mass: [4.0, 6.0]\ncooperative:\n  min_damping: 2.0\n")
    assert load_config(path) == ControllerConfig(mass=(4.0, 6.0), cooperative={"min_damping": 2.0})
    path.write_text("mass: [4.0, : 6.0\n")
    with pytest.raises(ValueError, match="gains.yaml: not valid YAML"):
        load_config(path)
