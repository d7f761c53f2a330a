import dataclasses
import warnings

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


def test_link_fields_are_keywords():
    """Modified and standard DH order the four parameters differently: no positional Link."""
    with pytest.raises(TypeError):
        rne.Link(np.pi / 2, 1.0)
    link = rne.Link(alpha=np.pi / 2, a=1.0)
    assert (link.alpha, link.a) == (np.pi / 2, 1.0)


def test_link_frame_data_read_back_as_given(rng):
    """from_dh stores the data in the joint frames; link_com / link_inertia give the user's frame back."""
    I = np.array([[0.3, 0.01, 0.02], [0.01, 0.2, 0.0], [0.02, 0.0, 0.25]])
    m = rne.Model.from_dh([rne.Link(a=1.0, alpha=0.7, mass=1.0, com=(-0.5, 0.1, 0.2), inertia=I)])
    np.testing.assert_allclose(m.com[0, 0], 0.5)                          # the joint frame: the x-screw away
    np.testing.assert_allclose(m.link_com, [[-0.5, 0.1, 0.2]], atol=1e-15)
    np.testing.assert_allclose(m.link_inertia, [I], atol=1e-15)
    links = random_links(rng, 4)
    for build in (rne.Model.from_dh, rne.Model.from_mdh):
        arm = build(links)
        np.testing.assert_allclose(arm.link_com, [link.com for link in links], atol=1e-14)
        np.testing.assert_allclose(arm.link_inertia, [link.inertia for link in links], atol=1e-14)
        moved = arm.replace(link_com=arm.link_com + 0.1, link_inertia=2 * arm.link_inertia)
        np.testing.assert_allclose(moved.link_com, arm.link_com + 0.1, atol=1e-14)
        other = build([dataclasses.replace(k, com=np.add(k.com, 0.1), inertia=2 * k.inertia) for k in links])
        q = rng.normal(size=4)
        np.testing.assert_allclose(rne.mass_matrix(moved, q), rne.mass_matrix(other, q), rtol=1e-12)
    with pytest.raises(TypeError, match="both com"):
        arm.replace(com=arm.com, link_com=arm.link_com)
    with pytest.raises(ValueError, match="link_com must have shape"):
        arm.replace(link_com=[0, 0, 0])


def test_one_numbering_for_joints_and_link_frames():
    """Joints: 0-based indices or names.  Link frames: 0..n (0 the base) or names; frame i is body i - 1."""
    m = rne.models.puma560()
    assert m.joint_index(2) == m.joint_index("q3") == 2
    assert m.link_index(3) == 2 and m.link_index(0) == -1 and m.link_index(None) == 5
    three = m.reduced(tip=3)                                 # the joints that carry link frame 3: q[0..2]
    assert three.joint_names == ("q1", "q2", "q3")
    assert m.reduced(lock=[2]).joint_names == ("q1", "q2", "q4", "q5", "q6")   # lock=[2] locks q[2]
    q = np.radians([10, 20, 30, 40, 50, 60])
    np.testing.assert_allclose(rne.fkine(three, q[:3]), rne.fkine(m, q, 3), atol=1e-15)
    for call, error, match in [
        (lambda: m.joint_index(6), ValueError, r"joint index must be in 0..5 \(0-based\)"),
        (lambda: m.joint_index(1.0), TypeError, "0-based indices 0..5 or names"),
        (lambda: m.reduced(lock=["q7"]), ValueError, "lock: joint 'q7' is not in this model"),
        (lambda: m.reduced(tip=0), ValueError, "tip: 0 is the base frame"),
        (lambda: m.reduced(tip=7), ValueError, r"link must be in 0..6 \(0 is the base frame\)"),
        (lambda: rne.fkine(m, q, 7), ValueError, r"link must be in 0..6 \(0 is the base frame\)"),
        (lambda: rne.jacobian(m, q, frame=7), ValueError, "frame must be 'base', 'tool', a frame number 0..6"),
        (lambda: rne.cartesian_dynamics(m, q, q, link=0), ValueError, r"a moving link \(1..n\)"),
        (lambda: rne.link_kinematics(m, q, q, q, link=0), ValueError, r"a moving link \(1..n\)"),
    ]:
        with pytest.raises(error, match=match):
            call()


def test_craig_style_izz_only_data_say_how_to_proceed():
    with pytest.raises(ValueError, match=r"check_inertia=False.*|diag\(0, Izz, Izz\)") as err:
        rne.Model.from_mdh([rne.Link(mass=20.0, com=(2, 0, 0), inertia=np.diag([0, 0, 0.5]))])
    assert "diag(0, Izz, Izz)" in str(err.value) and "check_inertia=False" in str(err.value)
    # both ways out give the planar arm the same dynamics
    given = rne.Model.from_mdh([rne.Link(mass=20.0, com=(2, 0, 0), inertia=np.diag([0, 0, 0.5]))], check_inertia=False)
    thin = rne.Model.from_mdh([rne.Link(mass=20.0, com=(2, 0, 0), inertia=np.diag([0, 0.5, 0.5]))])
    np.testing.assert_array_equal(rne.rnea(given, [0.3], [1.0], [2.0]), rne.rnea(thin, [0.3], [1.0], [2.0]))


def test_help_on_model_explains_itself():
    import pydoc

    text = pydoc.render_doc(rne.Model, renderer=pydoc.plaintext)
    for phrase in ("joint frame", "link frame", "link_com", "0-based", "from_mdh", "from_urdf", "replace"):
        assert phrase in text, phrase
    assert "module docstring" not in text


def test_positional_link_says_why_keywords():
    """The TypeError of a positional Link names the reason: the DH conventions order the parameters differently."""
    with pytest.raises(TypeError, match=r"keyword arguments only, got 2 positional: the two DH conventions order"):
        rne.Link(0, 1.0)
    with pytest.raises(TypeError, match="ambiguous"):
        rne.Link(np.pi / 2, a=1.0)


def test_locking_beyond_the_limits_warns():
    m = rne.models.puma560()                                 # q2 moves in [-45, 225] deg
    with pytest.warns(UserWarning, match=r"lock: joint 'q2' locked at -1\.5 rad, outside its limits "
                                         r"\[-0\.785398, 3\.92699\] rad"):
        m.reduced(lock={"q2": -1.5})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.reduced(lock={"q2": 0.4, "q3": m.qlim[2, 0]})      # within the limits (the lower one itself): silent
        m.reduced(tip=3)                                     # joints locked by a tip at 0 are not checked


def test_an_unpickled_model_is_known_by_its_content_not_by_the_digest_it_carries():
    """A pickle that carries a genuine model's digest with other masses is its own model, never the genuine one."""
    import pickle

    from rne.model.identity import _restore

    genuine = rne.models.puma560()
    twin = pickle.loads(pickle.dumps(genuine))
    assert twin.digest == genuine.digest and np.array_equal(twin.mass, genuine.mass)
    restore, (cls, digest, fields) = genuine.__reduce__()
    forged = restore(cls, digest, {**fields, "mass": fields["mass"] * 10})           # the genuine digest, 10x masses
    assert forged.digest != genuine.digest and np.array_equal(forged.mass, genuine.mass * 10)
    again = pickle.loads(pickle.dumps(genuine))                                      # the registry is not poisoned
    assert np.array_equal(again.mass, genuine.mass)
    assert _restore(type(genuine), "0" * 64, fields).digest == genuine.digest


def test_model_arrays_stay_read_only_for_good():
    model = rne.models.puma560()
    arrays = {name: value for name, value in vars(model).items() if isinstance(value, np.ndarray)}
    assert {"mass", "com", "inertia", "parent", "prismatic", "gravity"} <= set(arrays)
    for value in arrays.values():
        with pytest.raises(ValueError):
            value.flags.writeable = True
        with pytest.raises(ValueError):
            value.reshape(-1)[0] = 1


def test_an_armature_that_overflows_is_refused():
    link = dict(mass=1.0, com=(0.5, 0, 0), inertia=np.diag([0, 0.1, 0.1]))
    with pytest.raises(ValueError, match=r"link 1: armature 1e\+300 x gear_ratio"):
        rne.Model.from_mdh([rne.Link(**link, armature=1e300, gear_ratio=1e10), rne.Link(a=1.0, **link)])
