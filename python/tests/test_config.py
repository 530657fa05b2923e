"""rodflow.Config: the same validation as the command line."""

import pytest

import rodflow


def test_default_is_the_built_in_default():
    c = rodflow.Config()
    assert c == rodflow.Config.from_toml("")
    assert c["particles.count"] == 1000
    assert c["particles.aspect_ratio"] == 2.0
    assert "[particles]" in rodflow.default_toml()


def test_dict_toml_and_file_agree(tmp_path):
    d = {"particles": {"count": 300, "aspect_ratio": 1.5}, "contact": {"friction": 0.2}}
    text = "[particles]\ncount = 300\naspect_ratio = 1.5\n[contact]\nfriction = 0.2\n"
    f = tmp_path / "c.toml"
    f.write_text(text)
    a = rodflow.Config(d)
    assert a == rodflow.Config.from_dict(d)
    assert a == rodflow.Config.from_toml(text)
    assert a == rodflow.Config(text)
    assert a == rodflow.Config(f)
    assert a == rodflow.Config(str(f))
    assert a == rodflow.Config.from_file(f)
    assert a["contact.friction"] == 0.2
    # Every value round-trips through to_dict and to_toml.
    assert rodflow.Config(a.to_dict()) == a
    assert rodflow.Config.from_toml(a.to_toml()) == a


def test_overrides_as_on_the_command_line():
    a = rodflow.Config(None, ["contact.friction=0.7", "run.seed=5"])
    assert a["contact.friction"] == 0.7 and a["run.seed"] == 5
    assert a.with_set(["run.seed=6"])["run.seed"] == 6
    with pytest.raises(rodflow.ConfigError, match="--set"):
        rodflow.Config(None, ["contact.friction"])


def test_out_of_range_names_key_range_and_line():
    with pytest.raises(rodflow.ConfigError) as e:
        rodflow.Config.from_toml("[particles]\ncount = 300\n[contact]\nfriction = -1\n")
    err = e.value
    assert isinstance(err, ValueError)
    assert err.key == "contact.friction"
    assert err.value == "-1"
    assert err.allowed == "mu_p >= 0"
    assert err.line == 4
    assert "line 4" in str(err) and "`contact.friction` = -1 is out of range" in str(err)


def test_dict_errors_name_the_key_without_a_line():
    with pytest.raises(rodflow.ConfigError) as e:
        rodflow.Config({"shear": {"inertial_number": 0.0}})
    assert e.value.key == "shear.inertial_number"
    assert e.value.line is None
    assert "allowed" in str(e.value)


def test_unknown_key_and_bad_syntax():
    with pytest.raises(rodflow.ConfigError, match="unknown key `contact.frction`") as e:
        rodflow.Config({"contact": {"frction": 1.0}})
    assert e.value.key == "contact.frction"
    with pytest.raises(rodflow.ConfigError, match="must be a whole number") as e:
        rodflow.Config({"particles": {"count": "300"}})
    assert e.value.key == "particles.count"
    assert "usize" not in str(e.value)
    with pytest.raises(rodflow.ConfigError) as e:
        rodflow.Config(None, ["run.strain=abc"])
    assert e.value.key == "run.strain"
    with pytest.raises(rodflow.ConfigError, match="line 2"):
        rodflow.Config.from_toml("[contact]\nfriction = = 1\n")
    with pytest.raises(TypeError):
        rodflow.Config({"contact": {"friction": object()}})
    with pytest.raises(OSError):
        rodflow.Config("no-such-file.toml")


def test_derived_quantities():
    d = rodflow.Config().derived()
    assert d["dt"] > 0 and d["shear_rate"] > 0
    assert d["collision_time"] / d["dt"] == pytest.approx(50, rel=0.01)


def test_dir_shows_the_api_only():
    names = dir(rodflow)
    assert "Config" in names and "run" in names and "__version__" in names
    for private in ("np", "os", "json", "Any", "csv", "pathlib"):
        assert private not in names
