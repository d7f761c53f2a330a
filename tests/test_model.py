import numpy as np
import pytest

import rne
from conftest import random_links


def test_link_is_a_plain_record():
    link = rne.Link(a="l1", mass=object())
    assert link.a == "l1"


def test_from_mdh_basic_fields():
    m = rne.models.craig3()
    assert m.n == 3 and m.joint_names == ("q1", "q2", "q3")
    np.testing.assert_array_equal(m.gravity, [0, -9.8, 0])
    np.testing.assert_array_equal(m.parent, [-1, 0, 1])
    assert m.link_names == ("link1", "link2", "link3")
    with pytest.raises(ValueError):
        m.gravity[0] = 1.0  # immutable


def test_replace_gravity_and_friction():
    m = rne.models.craig3()
    m2 = m.replace(gravity=(0, 0, 0), viscous=[5, 5, 5], coulomb=0.1)
    np.testing.assert_array_equal(m2.gravity, 0)
    np.testing.assert_array_equal(m2.viscous, 5)
    np.testing.assert_array_equal(m2.coulomb, 0.1)
    np.testing.assert_array_equal(m.viscous, 0)  # the original is untouched
    tau = rne.rnea(m2, [0.1, 0.2, 0.3], [1.0, -1.0, 0.0], [0, 0, 0])
    tau0 = rne.rnea(m.replace(gravity=(0, 0, 0)), [0.1, 0.2, 0.3], [1.0, -1.0, 0.0], [0, 0, 0])
    np.testing.assert_allclose(tau - tau0, [5.1, -5.1, 0.0], rtol=1e-12)
    with pytest.raises(TypeError, match="unknown fields"):
        m.replace(colour="red")


def test_replace_asymmetric_coulomb_per_joint():
    m = rne.models.craig3().replace(coulomb=[[1, 2], [3, 4], [5, 6]])
    np.testing.assert_array_equal(rne.friction_torques(m, [1.0, -1.0, 0.0]), [1.0, -4.0, 0.0])


def test_armature_through_gear_ratio():
    """Craig ex. 6.11: a rotor of inertia Im behind a 100:1 gear adds 100^2 Im at the joint."""
    Izz, Im = 1.0, 0.01
    link = rne.Link(mass=1.0, inertia=np.diag([0.5, 0.5, Izz]), armature=Im, gear_ratio=100)
    m = rne.Model.from_mdh([link])
    np.testing.assert_allclose(rne.mass_matrix(m, [0.3]), [[Izz + 100**2 * Im]])
    # seen from the motor shaft the same inertia is divided by the ratio squared
    assert np.isclose(rne.mass_matrix(m, [0.0])[0, 0] / 100**2, Im + Izz / 100**2)


def test_named_joints_and_links(rng):
    links = random_links(rng, 3)
    for i, link in enumerate(links):
        link.name = f"L{i}"
    m = rne.Model.from_dh(links)
    assert m.link_names == ("L0", "L1", "L2")
    np.testing.assert_allclose(rne.fkine(m, [0.1, 0.2, 0.3], link="L1"), rne.fkine(m, [0.1, 0.2, 0.3], link=2))


@pytest.mark.parametrize("kwargs, match", [
    (dict(mass=-1.0), "mass must be >= 0"),
    (dict(mass=1.0, inertia=[[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]), "not symmetric"),
    (dict(mass=1.0, inertia=np.diag([0.1, 0.1, 1.0])), "triangle"),
    (dict(mass=1.0, inertia=np.diag([-1.0, 1.0, 1.0])), "semi-definite"),
    (dict(joint="S"), "joint must be 'R'"),
    (dict(a=float("nan")), "finite"),
    (dict(com=(0, 0)), "shape"),
    (dict(viscous=-1.0), "viscous"),
    (dict(coulomb=(1, 2, 3)), "coulomb"),
])
def test_bad_links_are_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rne.Model.from_mdh([rne.Link(**kwargs)])


def test_bad_model_arguments():
    with pytest.raises(ValueError, match="at least one"):
        rne.Model.from_mdh([])
    with pytest.raises(TypeError, match="rne.Link"):
        rne.Model.from_dh([(0, 0, 0, 0)])
    with pytest.raises(ValueError, match="gravity"):
        rne.Model.from_mdh([rne.Link()], gravity=(0, 9.8))
    with pytest.raises(TypeError, match="real number"):
        rne.Model.from_mdh([rne.Link(a="x")])


def test_unphysical_data_can_be_accepted_explicitly():
    link = rne.Link(mass=0.0, inertia=np.diag([0.0, 0.35, 0.0]))
    with pytest.raises(ValueError):
        rne.Model.from_dh([link])
    rne.Model.from_dh([link], check_inertia=False)
