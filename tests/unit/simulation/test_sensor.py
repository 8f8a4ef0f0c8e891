"""Force sensor model: ideal pass-through, first-order low-pass, noise, reporting threshold."""

import math

import numpy as np
import pytest

import wbc
from wbc.simulation import ForceSensor, LinkForce, SensorConfig


def test_ideal_sensor_passes_the_true_force():
    sensor = ForceSensor(4, 1e-3)
    forces = np.arange(12.0).reshape(4, 3)
    assert np.array_equal(sensor.read(forces), forces)


def test_filtered_step_response_is_first_order():
    cutoff = 50.0
    sensor = ForceSensor(1, 1e-3, SensorConfig(kind="filtered", cutoff_hz=cutoff))
    step = np.array([[10.0, 0.0, 0.0]])
    readings = np.array([sensor.read(step)[0, 0] for _ in range(40)])
    a = math.exp(-2 * math.pi * cutoff * 1e-3)
    expected = 10.0 * (1.0 - a ** np.arange(1, 41))
    assert np.allclose(readings, expected)
    assert readings[0] < 5.0 < readings[-1]  # a lag, then it gets there


def test_filter_attenuates_noise():
    raw = ForceSensor(1, 1e-3, SensorConfig(kind="filtered", noise_std=2.0, cutoff_hz=1e6))
    smooth = ForceSensor(1, 1e-3, SensorConfig(kind="filtered", noise_std=2.0, cutoff_hz=20.0))
    zero = np.zeros((1, 3))
    raw_std = np.std([raw.read(zero) for _ in range(2000)])
    smooth_std = np.std([smooth.read(zero) for _ in range(2000)])
    assert raw_std == pytest.approx(2.0, rel=0.1)
    assert smooth_std < 0.5 * raw_std


def test_contacts_reports_links_above_threshold():
    if not hasattr(wbc, "Contact"):
        pytest.skip("wbc.Contact (the controller) has not landed")
    sensor = ForceSensor(4, 1e-3, SensorConfig(threshold=1.0))
    forces = [
        LinkForce(2, np.array([-5.0, 0.0, 0.0]), np.array([0.8, 0.0, 0.0])),
        LinkForce(3, np.array([0.0, 0.3, 0.0]), np.array([1.0, 0.0, 0.0])),
    ]
    contacts = sensor.contacts(forces, use_point=True)
    assert len(contacts) == 1
    assert contacts[0].link == 2
    assert np.allclose(contacts[0].force, [-5.0, 0.0, 0.0])


def test_bad_shapes_and_settings_are_rejected():
    with pytest.raises(ValueError):
        ForceSensor(4, 1e-3).read(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        SensorConfig(kind="magic")
