"""Parameter schema, YAML loading and validation messages."""

from pathlib import Path

import pytest
import yaml

from auv_domp.config import Config, ConfigError, config_from_flat, flatten, load_config, SPECS

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'


def test_embedded_defaults_are_the_paper_file():
    assert load_config(CONFIG_DIR / 'paper.yaml') == Config()


@pytest.mark.parametrize('path', sorted(CONFIG_DIR.glob('*.yaml')), ids=lambda p: p.name)
def test_config_files_load_and_use_ros_types(path):
    load_config(path)
    # rclpy refuses an integer where a double is declared: floats need a decimal point.
    document = yaml.safe_load(path.read_text())
    for block in document.values():
        for group, values in block['ros__parameters'].items():
            for key, value in values.items():
                spec = SPECS[f'{group}.{key}']
                if spec.kind is float:
                    assert isinstance(value, float), f'{path.name}: {spec.name} = {value!r}'
                if spec.kind is list:
                    assert all(isinstance(v, float) for v in value), f'{spec.name} = {value!r}'


def test_derived_coefficients_match_the_spec():
    vehicle = Config().vehicle
    assert vehicle.m11 == pytest.approx(31.43)
    assert vehicle.m22 == pytest.approx(66.0)
    assert vehicle.m33 == pytest.approx(66.0)
    assert (vehicle.d22, vehicle.d33) == (262.0, 188.0)
    assert vehicle.N_max == pytest.approx(6.15 * 2.5 ** 2 * 0.2617993877991494)
    assert Config().replace(vehicle__m33_override=5.0).vehicle.m33 == 5.0


@pytest.mark.parametrize('name, value, message', [
    ('vehicle.m', -1.0, r'vehicle\.m = -1\.0 must be > 0'),
    ('observer.eps', [1.0, 0.0, 1.0, 1.0], r'observer\.eps = .* must be >= 0.0001'),
    ('observer.a1', [1.0, 1.0], r'observer\.a1 = .* must have 4 elements'),
    ('mpc.Np', 0, r'mpc\.Np = 0 must be >= 1'),
    ('mpc.Nc', 20, r'mpc\.Nc = 20 must be <= mpc\.Np = 10'),
    ('mpc.Q', [1.0, -1.0, 0.0, 0.0], r'mpc\.Q = .* must be >= 0'),
    ('mpc.solver', 'fmincon', r'mpc\.solver = .fmincon. must be one of condensed, sqp, ipopt'),
    ('mpc.Np', 2.5, r'mpc\.Np = 2\.5 must be of type int'),
    ('vehicle.u', float('nan'), r'vehicle\.u = nan must be finite'),
    ('observer.rate', 2.5, r'observer\.rate = 2\.5 Hz must be a whole multiple'),
    ('line.end', [0.0, 0.0], r'line\.end = .* must differ from line\.start'),
    ('mpc.horizon', 3, r"unknown parameter 'mpc\.horizon'"),
])
def test_invalid_values_name_the_parameter(name, value, message):
    values = flatten(Config())
    values[name] = value
    with pytest.raises(ConfigError, match=message):
        config_from_flat(values)


def test_unstable_observer_is_refused_with_the_fix():
    values = flatten(Config())
    values.update({'observer.method': 'euler', 'observer.eps': [1.0, 1.0, 0.01, 1.0]})
    with pytest.raises(ConfigError, match=r'observer\.eps\[2\] = 0\.01 .* observer\.substeps >= '):
        config_from_flat(values)


def test_an_unstable_vertical_observer_is_refused_naming_its_own_gains():
    # The vertical observer runs at the observer's rate and method with vertical.a1/a2/eps:
    # the same discrete check, in the vertical group's names; off, its gains are not used.
    values = flatten(Config())
    values.update({'observer.method': 'euler', 'observer.substeps': 1,
                   'vertical.eps': [0.01, 0.5, 0.5, 0.5], 'vertical.enabled': True})
    with pytest.raises(ConfigError, match=r'^vertical\.eps\[0\] = 0\.01 s \(e_z channel.* '
                       r'observer\.substeps >= 8, raise vertical\.eps'):
        config_from_flat(values)
    values['observer.substeps'] = 8
    config_from_flat(values)
    values.update({'observer.substeps': 1, 'vertical.enabled': False})
    config_from_flat(values)


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match='missing.yaml: parameter file not found'):
        load_config(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('a: [unclosed\n')
    with pytest.raises(ConfigError, match='bad.yaml: not valid YAML'):
        load_config(bad)
    flat = tmp_path / 'flat.yaml'
    flat.write_text('mpc:\n  Np: 3\n')
    with pytest.raises(ConfigError, match='flat.yaml: no "ros__parameters" block'):
        load_config(flat)
    wrong = tmp_path / 'wrong.yaml'
    wrong.write_text('mpc_node:\n  ros__parameters:\n    mpc:\n      Np: -3\n')
    with pytest.raises(ConfigError, match=r'wrong.yaml: mpc\.Np = -3 must be >= 1'):
        load_config(wrong)


def test_node_blocks_apply_by_name(tmp_path):
    path = tmp_path / 'nodes.yaml'
    path.write_text('/**:\n  ros__parameters:\n    mpc:\n      Np: 12\n      Nc: 12\n'
                    'mpc_node:\n  ros__parameters:\n    mpc:\n      Nc: 5\n')
    assert load_config(path, 'mpc_node').mpc.Nc == 5
    assert load_config(path, 'observer_node').mpc.Nc == 12


BOMB = ''.join(f'{name}: &{name} [{", ".join([f"*{prev}" if prev else "lol"] * 9)}]\n'
               for prev, name in zip(['', 'a', 'b', 'c', 'd', 'e', 'f'], 'abcdefg'))
"""A "billion laughs" YAML of under 400 bytes: seven levels of nine aliases (9^7 leaves)."""


@pytest.mark.parametrize('text, reason', [
    (BOMB + '/**:\n  ros__parameters:\n    mpc: {Np: *g}\n', 'aliases are not accepted'),
    ('/**:\n  ros__parameters:\n    mpc: {Np: ' + '[' * 100_000 + ']' * 100_000 + '}\n',
     'nested too deep'),
    ('/**:\n  ros__parameters:\n    mpc: {solver: ' + 'x' * (5 << 20) + '}\n',
     'more than 4194304 characters'),
])
def test_hostile_yaml_is_refused_in_one_short_line(tmp_path, text, reason):
    from auv_domp.config import config_from_text

    path = tmp_path / 'hostile.yaml'
    path.write_text(text)
    for read in (lambda: load_config(path), lambda: config_from_text(text, 'stored')):
        with pytest.raises(ConfigError, match=reason) as err:
            read()
        assert len(str(err.value)) < 300 and '\n' not in str(err.value)


def test_a_huge_value_is_not_formatted_into_the_message():
    with pytest.raises(ConfigError) as err:
        config_from_flat({'mpc.solver': 'x' * 100_000})
    assert len(str(err.value)) < 400 and "'xxxxx" in str(err.value)


def test_a_misspelled_parameter_is_named_with_the_nearest_one():
    with pytest.raises(ConfigError, match="unknown parameter 'mpc.NP'; did you mean 'mpc.Np'"):
        config_from_flat({'mpc.NP': 5})
    with pytest.raises(ConfigError) as err:
        config_from_flat({'nothing.like.it': 5})
    assert 'did you mean' not in str(err.value)
