"""Loading, validating, editing and saving plant configurations."""

from __future__ import annotations

import math
from importlib import resources

import cohydra
import pytest
from cohydra import CohydraError, Config, ConfigError, load_config
from hypothesis import given
from hypothesis import strategies as st


@pytest.fixture(scope="module")
def magnum() -> Config:
    return load_config("magnum")


def _field_of(cfg: Config, changes: dict) -> str:
    """The field named by the ConfigError that ``changes`` provoke."""
    with pytest.raises(ConfigError) as info:
        cfg.with_changes(changes)
    err = info.value
    assert err.field is not None
    assert err.field in str(err), "the message must name the field"
    return err.field


# ----------------------------------------------------------------- the benchmark


def test_magnum_loads(magnum: Config) -> None:
    assert magnum.name == "magnum"
    assert magnum.n_robots == 2
    assert magnum.n_cylinders == 6
    assert magnum["object.mass"] == 80.0
    assert magnum["object"]["inertia"] == pytest.approx(80.0 * (0.5**2 + 0.3**2) / 12.0)
    assert magnum["robots[1].actuators[2].stroke"] == pytest.approx(0.1016)
    assert sum(r["alpha"] for r in magnum["robots"]) == pytest.approx(1.0)
    assert "magnum" in cohydra.available_configs()
    assert "magnum" in repr(magnum)


def test_defaults_are_filled() -> None:
    cfg = load_config("magnum")
    raw = cfg.to_dict()
    del raw["gravity"]
    del raw["hydraulics"]["u_max"]
    filled = load_config(raw)
    assert filled["gravity"] == pytest.approx(9.81)
    assert filled["hydraulics.u_max"] == pytest.approx(10.0)


def test_load_accepts_path_dict_and_config(magnum: Config, tmp_path) -> None:
    path = magnum.save(tmp_path / "copy.toml")
    assert load_config(path) == magnum
    assert load_config(str(path)) == magnum
    assert load_config(magnum.to_dict()) == magnum
    assert load_config(magnum) is magnum
    assert Config(magnum.to_dict()) == magnum


def test_copies_protect_the_config(magnum: Config) -> None:
    data = magnum.data
    data["object"]["mass"] = -1.0
    magnum["object"]["mass"] = -1.0
    magnum.to_dict()["robots"][0]["alpha"] = 7.0
    assert magnum["object.mass"] == 80.0
    assert magnum["robots[0].alpha"] == 0.5


def test_with_changes_and_replace(magnum: Config) -> None:
    new = magnum.with_changes({"object.mass": 90.0, "robots[0].alpha": 0.6, "robots[1].alpha": 0.4})
    assert new["object.mass"] == 90.0
    assert new["robots[0].alpha"] == 0.6
    assert magnum["object.mass"] == 80.0
    assert magnum.replace(object__mass=90.0)["object.mass"] == 90.0
    assert magnum.replace(gravity=9.8)["gravity"] == 9.8


def test_save_round_trip(magnum: Config, tmp_path) -> None:
    cfg = magnum.with_changes({"name": 'odd "name"\tx', "friction.model": "lugre"})
    path = cfg.save(tmp_path / "sub" / "cfg.toml")
    assert load_config(path) == cfg


def test_json_is_the_normalized_data(magnum: Config) -> None:
    import json

    assert json.loads(magnum.to_json()) == magnum.to_dict()


# ----------------------------------------------------------------- bad input


def test_config_error_is_value_error() -> None:
    assert issubclass(ConfigError, ValueError)
    assert issubclass(ConfigError, CohydraError)
    err = ConfigError("must be positive", "object.mass")
    assert err.field == "object.mass"
    assert "object.mass" in str(err)


def test_unknown_top_level_key(magnum: Config) -> None:
    assert _field_of(magnum, {"bogus": 1.0}) == "bogus"


def test_unknown_nested_key(magnum: Config) -> None:
    assert _field_of(magnum, {"object.bogus": 1.0}) == "object.bogus"
    assert _field_of(magnum, {"robots[1].actuators[0].bogus": 1.0}) == "robots[1].actuators[0].bogus"


def test_wrong_shape(magnum: Config) -> None:
    field = _field_of(magnum, {"robots[0].link_lengths": [0.5, 0.3]})
    assert field.startswith("robots[0].link_lengths")


@pytest.mark.parametrize(
    "path",
    ["object.mass", "robots[0].link_masses[1]", "robots[1].link_lengths[2]", "object.inertia"],
)
def test_negative_values(magnum: Config, path: str) -> None:
    assert _field_of(magnum, {path: -1.0}) == path


@pytest.mark.parametrize(
    "path",
    [
        "robots[0].actuators[1].area_in",
        "robots[1].actuators[2].area_out",
        "robots[0].actuators[0].dead_volume_in",
        "robots[1].actuators[1].dead_volume_out",
    ],
)
def test_zero_area_or_volume(magnum: Config, path: str) -> None:
    assert _field_of(magnum, {path: 0.0}) == path


def test_alphas_must_sum_to_one(magnum: Config) -> None:
    assert _field_of(magnum, {"robots[1].alpha": 0.3}) == "robots[*].alpha"


def test_b_must_sum_to_zero(magnum: Config) -> None:
    assert _field_of(magnum, {"robots[1].b": 0.5}) == "robots[*].b"


def test_non_finite_in_nested_list(magnum: Config) -> None:
    assert _field_of(magnum, {"robots[0].joint_range_deg[1][0]": math.nan}) == "robots[0].joint_range_deg[1][0]"
    assert _field_of(magnum, {"robots[0].link_lengths[1]": math.inf}) == "robots[0].link_lengths[1]"


def test_non_finite_in_toml_file(tmp_path) -> None:
    text = resources.files("cohydra").joinpath("data", "magnum.toml").read_text("utf-8")
    text = text.replace("mass = 80.0", "mass = nan", 1)
    path = tmp_path / "nan.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.field == "object.mass"


@pytest.mark.parametrize(
    "changes",
    [
        {"initial.pose[0]": 5.0},
        {"initial.pose[1]": 5.0, "ground.enabled": False},
    ],
    ids=["x=5m", "y=5m-no-ground"],
)
def test_unreachable_initial_pose(magnum: Config, changes: dict) -> None:
    field = _field_of(magnum, changes)
    assert field.startswith("initial.pose")


def test_toml_syntax_error_names_the_file(tmp_path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("name = \n[object\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="broken.toml"):
        load_config(path)


def test_missing_file_or_name() -> None:
    with pytest.raises(ConfigError, match="no configuration"):
        load_config("no-such-benchmark")
    with pytest.raises(ConfigError):
        load_config(42)  # type: ignore[arg-type]


def test_malformed_paths(magnum: Config) -> None:
    with pytest.raises(ConfigError):
        magnum.with_changes({"robots[": 1})
    assert _field_of(magnum, {"robots[7].alpha": 0.5}) == "robots[7]"


# ----------------------------------------------------------------- properties


@given(mass=st.floats(min_value=1.0, max_value=500.0, allow_nan=False))
def test_any_positive_mass_validates(mass: float) -> None:
    cfg = load_config("magnum").with_changes({"object.mass": mass})
    assert cfg["object.mass"] == mass


@given(
    mass=st.one_of(
        st.floats(max_value=0.0, allow_nan=False, allow_infinity=False), st.just(-math.inf), st.just(math.nan)
    )
)
def test_non_positive_mass_names_the_field(mass: float) -> None:
    with pytest.raises(ConfigError) as info:
        load_config("magnum").with_changes({"object.mass": mass})
    assert info.value.field == "object.mass"


def test_values_survive_validation_exactly(magnum: Config) -> None:
    # the normalized document must carry every float bit for bit
    value = 180.74218249426642
    assert magnum.with_changes({"object.mass": value})["object.mass"] == value
