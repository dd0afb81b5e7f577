"""Hypothesis properties of the shortest Dubins length: invariances that hold exactly in
the geometry, so they test the implementation without a reference value."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings, strategies as st

from conftest import FULL_STRESS, stress_size
from test_dubins_reference import integrate, pose_error
from uavmission.dubins import length_matrix, shortest_length, shortest_path

coord = st.floats(-200, 200, allow_nan=False)
heading = st.floats(-10, 10, allow_nan=False)
pose = st.tuples(coord, coord, heading)
radius = st.floats(0.5, 50, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)

#: derandomized: the same examples on every run (reproducible CI); ``make stress``
#: runs the properties with many more, random examples
SETTINGS = settings(max_examples=stress_size(300, 20_000), deadline=None, derandomize=not FULL_STRESS)


def close(a, b, scale):
    return abs(float(a) - float(b)) <= 1e-8 * (scale + abs(float(a)))


def transform(q, ang, tx, ty):
    c, s = math.cos(ang), math.sin(ang)
    return (c * q[0] - s * q[1] + tx, s * q[0] + c * q[1] + ty, q[2] + ang)


@SETTINGS
@given(pose, pose, radius, angle, coord, coord)
def test_rotation_translation_invariance(q0, q1, rho, ang, tx, ty):
    a = shortest_length(q0, q1, rho)
    b = shortest_length(transform(q0, ang, tx, ty), transform(q1, ang, tx, ty), rho)
    assert close(a, b, rho)


@SETTINGS
@given(pose, pose, radius, st.floats(0.01, 100))
def test_scaling_with_rho(q0, q1, rho, k):
    a = shortest_length(q0, q1, rho)
    b = shortest_length((k * q0[0], k * q0[1], q0[2]), (k * q1[0], k * q1[1], q1[2]), k * rho)
    assert close(k * a, b, k * rho)


def reverse(q):
    return (q[0], q[1], q[2] + math.pi)


@SETTINGS
@given(pose, pose, radius)
def test_reversal(q0, q1, rho):
    a = shortest_length(q0, q1, rho)
    b = shortest_length(reverse(q1), reverse(q0), rho)
    assert close(a, b, rho)


@SETTINGS
@given(pose, pose, radius)
def test_heading_period(q0, q1, rho):
    a = shortest_length(q0, q1, rho)
    b = shortest_length((q0[0], q0[1], q0[2] + 2 * math.pi), (q1[0], q1[1], q1[2] - 4 * math.pi), rho)
    assert close(a, b, rho)


@SETTINGS
@given(pose, pose, radius)
def test_bounds_and_path_end(q0, q1, rho):
    length = float(shortest_length(q0, q1, rho))
    d = math.hypot(q1[0] - q0[0], q1[1] - q0[1])
    # never shorter than the straight distance (up to the kernel's 1e-9 rho
    # tangency/snap tolerances, which compose to a few 1e-9 rho); never longer than
    # the LSL bound: the centre line is at most d + 2 rho, the arcs < 4 pi rho together
    assert length >= d * (1 - 1e-12) - 1e-8 * rho
    assert length <= d + 2 * rho + 4 * math.pi * rho + 1e-9
    path = shortest_path(q0, q1, rho)
    assert close(path.length, length, rho)
    end, _ = integrate(q0, path.word, path.segment_lengths, rho, steps_per_rho=200)
    assert pose_error(end, q1) < 1e-4 * rho


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.tuples(coord, coord), st.tuples(coord, coord), radius, st.integers(1, 12), st.integers(1, 12))
def test_length_matrix_equals_pairs(p0, p1, rho, k0, k1):
    h0 = np.linspace(0, 2 * np.pi, k0, endpoint=False)
    h1 = np.linspace(-np.pi, np.pi, k1, endpoint=False)
    M = length_matrix(p0, p1, h0, h1, rho)
    H0, H1 = np.meshgrid(h0, h1, indexing="ij")
    q0 = np.stack([np.full_like(H0, p0[0]), np.full_like(H0, p0[1]), H0], -1)
    q1 = np.stack([np.full_like(H1, p1[0]), np.full_like(H1, p1[1]), H1], -1)
    assert np.allclose(M, shortest_length(q0, q1, rho), rtol=1e-12, atol=1e-12 * rho)
