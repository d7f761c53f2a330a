import numpy as np
import pytest

from rne import inertia


def test_cylinder_about_each_axis_is_craig_6_1():
    m, r, h = 2.0, 0.1, 0.5
    for k, axis in enumerate("xyz"):
        I = inertia.cylinder(m, r, h, axis=axis)
        expected = np.full(3, m * (3 * r**2 + h**2) / 12)
        expected[k] = m * r**2 / 2
        np.testing.assert_allclose(I, np.diag(expected), rtol=1e-15)


def test_box_rod_sphere_point():
    np.testing.assert_allclose(inertia.box(12.0, 1.0, 2.0, 3.0), np.diag([13.0, 10.0, 5.0]))
    np.testing.assert_allclose(inertia.rod(3.0, 2.0, axis="y"), np.diag([1.0, 0.0, 1.0]))
    np.testing.assert_allclose(inertia.sphere(5.0, 1.0), 2 * np.eye(3))
    assert not inertia.point_mass().any()


def test_box_thin_limit_is_rod():
    np.testing.assert_allclose(inertia.box(3.0, 2.0, 0.0, 0.0), inertia.rod(3.0, 2.0, "x"))


def test_parallel_axis_matches_point_sum():
    # eight point masses at the corners of a cube: inertia about a corner by direct sum
    pts = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    direct = sum(p @ p * np.eye(3) - np.outer(p, p) for p in pts)
    com = pts.mean(axis=0)
    about_com = sum((p - com) @ (p - com) * np.eye(3) - np.outer(p - com, p - com) for p in pts)
    np.testing.assert_allclose(inertia.parallel_axis(about_com, 8.0, com), direct, atol=1e-14)


def test_rotate_moves_axes():
    I = inertia.cylinder(1.0, 0.2, 1.0, axis="z")
    Ry = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # z -> x
    np.testing.assert_allclose(inertia.rotate(I, Ry), inertia.cylinder(1.0, 0.2, 1.0, axis="x"), atol=1e-15)
    with pytest.raises(ValueError, match="rotation"):
        inertia.rotate(I, 2 * np.eye(3))


def test_check_rejects_unphysical():
    inertia.check(np.diag([1.0, 1.0, 2.0]))  # a flat disc: on the boundary, allowed
    with pytest.raises(ValueError, match="triangle"):
        inertia.check(np.diag([0.0, 0.35, 0.0]))
    with pytest.raises(ValueError, match="semi-definite"):
        inertia.check(np.diag([-1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="symmetric"):
        inertia.check([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="shape"):
        inertia.check(np.eye(2))
    with pytest.raises(TypeError):
        inertia.check([["a", 0, 0], [0, 1, 0], [0, 0, 1]])
    assert inertia.is_physical(np.eye(3)) and not inertia.is_physical(np.diag([0, 0, 1.0]))


@pytest.mark.parametrize("call", [
    lambda: inertia.box(-1.0, 1, 1, 1),
    lambda: inertia.cylinder(1.0, float("nan"), 1.0),
    lambda: inertia.rod(1.0, 1.0, axis="w"),
    lambda: inertia.parallel_axis(np.eye(3), 1.0, (1, 2)),
])
def test_bad_arguments(call):
    with pytest.raises(ValueError):
        call()
