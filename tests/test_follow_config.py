"""Bad input of the track-following sections: every key and combination names itself.

:data:`BAD` rows are configurations (TOML text) and the key the error must name; they
run through :meth:`vsme.simulate.follow_system.FollowSystem.from_config` here and
through ``vsme follow`` in ``tests/test_cli_follow.py``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from vsme import ConfigError, ParameterError
from vsme.config import parse_config
from vsme.design.external import DiscreteController
from vsme.simulate.follow_system import FollowSystem

ROOT = Path(__file__).resolve().parents[1]
_SEC = "[secondary]\nmodes = [[40200.0, 0.008, 0.8]]\n"
_SECCTL = "[controller.secondary]\nnum = [0.5]\nden = [1.0, -0.5]\n"
_USER = '[controller]\nkind = "user"\n[controller.vcm]\nnum = [1.0, -0.9]\nden = [1.0, -0.5]\n'

#: (TOML text, the key the error names)
BAD = [
    ('[controller]\nkind = "user"\n', "controller.vcm"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nA = [[0.5]]\n', "controller.vcm.B"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nA = [[0.5]]\nB = [[1.0]]\nC = [[1.0]]\nD = [[0.0]]\n'
     'num = [1.0]\nden = [1.0]\n', "controller.vcm.num"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nnum = [1.0]\n', "controller.vcm.den"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nnum = [1.0, 2.0, 3.0]\nden = [1.0, 0.5]\n', "controller.vcm.num"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nA = [[0.5, 0.1]]\nB = [[1.0]]\nC = [[1.0]]\nD = [[0.0]]\n',
     "controller.vcm.A"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nA = [[0.5]]\nB = [[1.0], [2.0]]\nC = [[1.0]]\nD = [[0.0]]\n',
     "controller.vcm.B"),
    ('[controller]\nkind = "user"\n[controller.vcm]\nA = [[0.5]]\nB = [[1.0]]\nC = [[1.0]]\nD = [[0.0, 1.0]]\n',
     "controller.vcm.D"),
    ('[controller.vcm]\nnum = [1.0]\nden = [1.0]\n', "controller.vcm"),
    (_USER + "[controller.secondary_filter]\nnum = [1.0]\nden = [1.0]\n", "controller.secondary_filter"),
    ('[controller.vcm_filter]\nnum = [1.0]\nden = [1.0]\n', "controller.vcm_filter"),
    (_SEC, "controller.secondary"),
    (_SECCTL, "controller.secondary"),
    ('[controller]\nstructure = "decoupled"\n', "controller.structure"),
    ("[secondary]\nmodes = [[40200.0, 0.008, 0.8], [40200.0, 0.008, -0.8]]\n" + _SECCTL, "secondary.modes"),
    ("[secondary]\nmodes = [[40200.0, 1.5, 0.8]]\n" + _SECCTL, "secondary.modes[0].damping"),
    ('[disturbance]\ngenerator = "benchmark"\n', "follow.records"),
    ("[follow]\nduration_s = 0.01\nsettle_s = 0.02\n", "follow.settle_s"),
    ('[follow]\nengine = "lanes"\n', "follow.engine"),
    ('[follow]\nengine = "seek"\n' + _SEC + _SECCTL, "follow.engine"),
    ('[follow]\nengine = "seek"\n' + _USER, "follow.engine"),
    ('[follow]\nengine = "seek"\nrecords = 1\n[disturbance]\ngenerator = "benchmark"\n', "follow.engine"),
    ('[disturbance.rro]\ntable = "no-such-file.csv"\n', "disturbance.rro.table"),
    ('[disturbance.rro]\ntable_sha256 = "abc"\n', "disturbance.rro.table_sha256"),
    ("[disturbance.rro]\nharmonics = [[1.5, 0.01, 0.0]]\n", "disturbance.rro.harmonics[0]"),
    ("[disturbance.rro]\nharmonics = [[0.0, 0.01, 0.0]]\n", "disturbance.rro.harmonics[0]"),
    ("[disturbance.rotational_vibration]\nnum = [1.0]\n", "disturbance.rotational_vibration.den"),
    ("[disturbance.rotational_vibration]\nnum = [1.0]\nden = [1.0, -10.0]\n", "disturbance.rotational_vibration.den"),
    ("[disturbance.rotational_vibration]\nnum = [1.0, 0.0, 0.0]\nden = [1.0, 10.0]\n",
     "disturbance.rotational_vibration.num"),
    ("[disturbance.torque_noise]\nden = [1.0, 10.0]\n", "disturbance.torque_noise.num"),
    ("[disturbance.pes_noise]\nnum = [0.0]\nden = [1.0, 10.0]\n", "disturbance.pes_noise.num"),
    ("[disturbance.fan]\nresonances = [[2200.0, 1.0, 0.6]]\n", "disturbance.fan.resonances[0]"),
    ('[cases]\nnames = ["a", "b"]\ngain_factor = [1.0]\n', "cases.gain_factor"),
    ("[cases]\ngain_factor = [1.0]\n", "cases.gain_factor"),
    ('[cases]\nnames = ["a", "a"]\n', "cases.names"),
    ('[cases]\nnames = ["a"]\nsecondary_gain_factor = [1.0]\n', "cases.secondary_gain_factor"),
    ('[cases]\nnames = ["a"]\nmode_frequency_factor = [1.1]\n[drive.transfer_function]\nnum = [1.0e4]\n'
     'den = [1.0, 0.0, 0.0]\n', "cases.mode_frequency_factor"),
    ('[cases]\nnames = ["a"]\nmode_damping_factor = [0.0]\n', "cases.mode_damping_factor[0]"),
]


@pytest.mark.parametrize("text, key", BAD)
def test_follow_configuration_refused(text, key):
    with pytest.raises(ParameterError) as e:
        FollowSystem.from_config(parse_config(tomllib.loads(text)))
    assert e.value.name == key, str(e.value)
    assert isinstance(e.value, ConfigError)


def test_strings_key():
    with pytest.raises(ConfigError) as e:
        parse_config({"cases": {"names": ["a", 1]}})
    assert e.value.name == "cases.names[1]"
    with pytest.raises(ConfigError) as e:
        parse_config({"cases": {"names": ["x" * 61]}})
    assert e.value.name == "cases.names[0]"
    with pytest.raises(ConfigError) as e:
        parse_config({"cases": {"names": "a"}})
    assert e.value.name == "cases.names"


def test_seeks_refuse_the_track_following_stages():
    from vsme.simulate.system import SeekSystem

    for text, key in ((_USER, "controller.kind"), (_SEC + _SECCTL, "secondary.modes")):
        with pytest.raises(ConfigError) as e:
            SeekSystem.from_config(parse_config(tomllib.loads(text)))
        assert e.value.name == key


def test_good_user_controller_forms_agree():
    """The same controller as a transfer function, a state space and a python-control object."""
    import control
    import numpy as np

    tf = DiscreteController.from_transfer_function([0.4, -0.3], [1.0, -0.9])
    ss = DiscreteController.from_control(control.tf([0.4, -0.3], [1.0, -0.9], True))
    z = np.exp(1j * np.linspace(0.1, 3.0, 7))
    for c in (tf, ss):
        h = c.C @ np.linalg.solve(z[:, None, None] * np.eye(c.order) - c.A, np.broadcast_to(c.B, (7, 1, 1))) + c.D
        np.testing.assert_allclose(h[:, 0, 0], (0.4 * z - 0.3) / (z - 0.9), rtol=1e-12)
    with pytest.raises(ParameterError) as e:
        DiscreteController.from_control(control.tf([1.0], [1.0, 1.0]))
    assert e.value.name == "sys"


def test_both_examples_load():
    for name in ("ieej-benchmark.toml", "ieej-benchmark-vsme.toml"):
        from vsme.config import load_config

        fs = FollowSystem.from_config(load_config(ROOT / "examples" / name))
        assert len(fs.cases) == 9 and fs.secondary is not None
    assert fs.kind == "vsme" and fs.controller.structure == "decoupled"
