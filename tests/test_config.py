from __future__ import annotations

import math
import re

import pytest

import antenna


def test_defaults_are_the_paper_antenna() -> None:
    d = antenna.Config().to_dict()
    assert d["beam"]["length_m"] == 0.98
    assert d["beam"]["density_kg_per_m"] == pytest.approx(4.7e-3)
    assert d["motors"]["azimuth"]["coulomb_friction_v"] == 0.48
    assert d["motors"]["attitude"]["rotor_inertia_kg_m2"] == 1.85e-7
    assert d["simulation"]["elements"] == 100
    # Young modulus calibrated to eq. (2): near Table 1's 115 GPa, a few percent stiffer.
    assert 118e9 < d["beam"]["young_modulus_pa"] < 125e9


def test_round_trips_through_dict_and_toml() -> None:
    c = antenna.Config()
    assert antenna.Config.from_dict(c.to_dict()) == c
    assert antenna.Config.from_toml(c.to_toml()) == c
    assert antenna.Config.from_toml("") == c


def test_updated_merges_nested_keys() -> None:
    c = antenna.Config().updated({"beam": {"length_m": 0.5}, "simulation": {"elements": 20}})
    d = c.to_dict()
    assert d["beam"]["length_m"] == 0.5 and d["simulation"]["elements"] == 20
    assert d["beam"]["radius_m"] == 1e-3  # untouched keys keep their defaults


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"beam": {"length_m": -1.0}}, "beam.length_m"),
        ({"simulation": {"elements": 0}}, "simulation.elements"),
        ({"beam": {"young_modulus_pa": math.inf}}, "beam.young_modulus_pa"),
        ({"contact": {"stiffness_n_per_m": 0.0}}, "contact.stiffness_n_per_m"),
        (
            {"motors": {"azimuth": {"limit_min_rad": 1.0, "limit_max_rad": 0.0}}},
            "motors.azimuth.limit_max_rad",
        ),
    ],
)
def test_non_physical_values_name_the_key(overrides: dict, key: str) -> None:
    with pytest.raises(antenna.ConfigError, match=key.replace(".", r"\.")):
        antenna.Config().updated(overrides)


def test_unknown_keys_and_nan_are_refused() -> None:
    with pytest.raises(antenna.ConfigError, match="lenght_m"):
        antenna.Config().updated({"beam": {"lenght_m": 1.0}})
    with pytest.raises(antenna.ConfigError, match="lenght_m"):
        antenna.Config.from_toml("[beam]\nlenght_m = 1.0\n")
    with pytest.raises(antenna.ConfigError):
        antenna.Config().updated({"beam": {"radius_m": math.nan}})
    with pytest.raises(antenna.ConfigError, match="unknown variant `torus`"):
        antenna.Config().updated({"objects": [{"kind": "torus", "radius_m": 1.0}]})
    assert issubclass(antenna.ConfigError, ValueError)


def test_load_reports_a_missing_file(tmp_path) -> None:
    # A file that is not there is the storage's fault, not the configuration's: an OSError too.
    with pytest.raises(antenna.StorageError, match="No such file") as missing:
        antenna.Config.load(tmp_path / "absent.toml")
    assert isinstance(missing.value, OSError) and isinstance(missing.value, antenna.AntennaError)
    path = tmp_path / "antenna.toml"
    path.write_text("[simulation]\nelements = 30\n")
    assert antenna.Config.load(path).to_dict()["simulation"]["elements"] == 30


def test_the_shipped_configuration_file_is_the_default() -> None:
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "config" / "paper-antenna.toml"
    assert antenna.Config.load(path) == antenna.Config()


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"control": {"outer_order": 2.5}}, "control.outer_order"),
        ({"control": {"inner_pole_rad_s": 1.0}}, "control.inner_pole_rad_s"),
        ({"control": {"outer_zero_time_constant_s": 0.5}}, "control.outer_zero_time_constant_s"),
        ({"control": {"integer_gain_rad_per_nm": 1.7}}, "control.integer_time_constant_s"),
        ({"control": {"fractional_memory": 1}}, "control.fractional_memory"),
        ({"control": {"max_saturation_s": 0.0}}, "control.max_saturation_s"),
    ],
)
def test_non_physical_control_settings_name_their_key(overrides, key) -> None:
    with pytest.raises(antenna.ConfigError, match=key.replace(".", r"\.")):
        antenna.Config().updated(overrides)


def test_control_modes_and_methods_are_checked_by_name() -> None:
    with pytest.raises(antenna.ConfigError, match="unknown variant `fast`, expected one of `motor_only`"):
        antenna.Config().updated({"control": {"mode": "fast"}})
    c = antenna.Config().updated({"control": {"integer_gain_rad_per_nm": 1.5, "integer_time_constant_s": 0.05}})
    assert antenna.Controller(c).integer_controller() == {
        "gain": 1.5,
        "zero_time_constant_s": 0.0,
        "pole_time_constant_s": 0.05,
        "order": 1.0,
    }


def test_the_laboratory_profile_is_the_file_and_every_value_in_it_has_its_source() -> None:
    from pathlib import Path

    import tomllib

    path = Path(__file__).resolve().parent.parent / "config" / "paper-lab.toml"
    text = path.read_text()
    loaded = antenna.Config.load(path)
    assert loaded == antenna.Config.paper_lab()
    assert loaded != antenna.Config()
    # Every value the file writes is the value the engine reads.
    read = loaded.to_dict()

    def walk(table: dict, into: dict, key: str) -> None:
        for name, value in table.items():
            here = f"{key}.{name}" if key else name
            if isinstance(value, dict):
                walk(value, into[name], here)
            else:
                assert into[name] == value, here

    walk(tomllib.loads(text), read, "")
    # Every key carries its source: a comment on its line, or the comment that opens the run of
    # keys it belongs to (no blank line or section between).
    lines = [line.strip() for line in text.splitlines()]
    for i, line in enumerate(lines):
        if not line or line.startswith(("#", "[")):
            continue
        assert "=" in line, line
        above = i - 1
        while above >= 0 and lines[above] and not lines[above].startswith(("#", "[")):
            above -= 1
        assert "#" in line or lines[above].startswith("#"), f"no source beside {line!r}"


@pytest.mark.parametrize(
    ("overrides", "key", "why"),
    [
        ({"sensors": {"force_torque": {"delay_samples": 17}}}, "sensors.force_torque.delay_samples", "at most 16"),
        ({"sensors": {"force_torque": {"delay_samples": -1}}}, "sensors.force_torque.delay_samples", "usize"),
        ({"contact": {"tangential_stiffness_ratio": -1.0}}, "contact.tangential_stiffness_ratio", "positive"),
        ({"contact": {"tangential_stiffness_ratio": float("nan")}}, "contact.tangential_stiffness_ratio", "finite"),
        ({"contact": {"tangential_stiffness_ratio": 1e9}}, "contact.tangential_stiffness_ratio", r"\(0, 10\]"),
    ],
)
def test_the_laboratory_physics_keys_refuse_what_is_not_physical(overrides, key, why) -> None:
    with pytest.raises(antenna.ConfigError, match=re.escape(key) + ".*" + why):
        antenna.Config().updated(overrides)
