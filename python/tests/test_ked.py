"""The Python package against the exact derivation it wraps.

The kernels (generated straight-line code) and ``ked.derive`` (the exact polynomials, as
strings) come from independent paths of the Rust side; evaluating the strings in floating
point at the same inputs must give the kernel's numbers to rounding (1e-13 of the largest
entry: a polynomial of a few dozen terms evaluated in another order).
"""

import math

import numpy as np
import pytest

import ked

INPUTS = dict(L=0.3, m=0.22, EA=1.4e6, EI=8.0, thetadot=31.4, thetaddot=-120.0, theta=0.5,
              x1dot=0.7, y1dot=-1.3, x1ddot=4.0, y1ddot=-2.5)


def exact(strings, values):
    """Evaluates ``ked.derive`` strings in floats (``^`` is a power)."""
    ns = dict(values)
    ns["c"], ns["s"] = math.cos(values["theta"]), math.sin(values["theta"])
    ev = lambda s: eval(s.replace("^", "**"), {"__builtins__": {}}, ns)  # noqa: E731
    if isinstance(strings[0], list):
        return np.array([[ev(s) for s in row] for row in strings])
    return np.array([ev(s) for s in strings])


def assert_close(got, want):
    assert got.shape == want.shape
    scale = np.abs(want).max()
    assert scale > 0
    assert np.abs(got - want).max() <= 1e-13 * scale


def test_the_issue_example_is_the_global_mass_matrix():
    m = ked.kernel("quintic", "mass", "global", L=0.3, m=0.22, theta=0.5)
    assert m.shape == (8, 8) and m.dtype == np.float64
    assert np.array_equal(m, m.T)
    objects = ked.derive("quintic")["objects"]
    assert_close(m, exact(objects["M_T"], dict(L=0.3, m=0.22, theta=0.5)))


@pytest.mark.parametrize("element", ["cubic", "quintic", "septic"])
@pytest.mark.parametrize(
    "block, frame, key",
    [
        ("mass", "local", "M_D"),
        ("stiffness", "local", "K"),
        ("dynamic_stiffness", "local", "K_D"),
        ("gyroscopic", "local", "gyroscopic"),
        ("load", "local", "Q"),
        ("load", "global", "Q_T"),
        ("dynamic_stiffness", "global", "K_T"),
        ("frame_damping", "global", "frame_damping_T"),
    ],
)
def test_kernels_agree_with_the_exact_derivation(element, block, frame, key):
    got = ked.kernel(element, block, frame, **INPUTS)
    want = exact(ked.derive(element)["objects"][key], INPUTS)
    assert_close(got, want)
    assert got.ndim == (1 if key.startswith("Q") else 2)


def test_derive_by_name_and_by_continuity():
    q = ked.derive("quintic")
    assert q == ked.derive(2)
    assert q["dofs"] == 8 and q["element"] == "quintic"
    assert q["dof_order"][:2] == ["u(0)", "w(0)"]
    k4 = ked.derive(4, axial_continuity=1)
    assert k4["element"] == "hermite_k4_a1" and k4["dofs"] == 14


def test_derived_strings_parse_in_sympy():
    sympy = pytest.importorskip("sympy")
    entry = ked.derive("quintic")["objects"]["M_D"][1][1]
    L, m = sympy.symbols("L m")
    assert sympy.simplify(sympy.sympify(entry) - sympy.Rational(181, 462) * m * L) == 0


def test_bad_input_names_the_field_and_value():
    with pytest.raises(KeyError, match="Lenght: unknown input"):
        ked.kernel("quintic", "mass", Lenght=0.3)
    with pytest.raises(TypeError, match="m: 'heavy' is not a number"):
        ked.kernel("quintic", "mass", L=0.3, m="heavy")
    with pytest.raises(ValueError, match="L: inf is not finite"):
        ked.kernel("quintic", "mass", L=math.inf)
    with pytest.raises(ValueError, match="no block 'mas'"):
        ked.kernel("quintic", "mas", L=0.3)
    with pytest.raises(ValueError, match="frame: 'world'"):
        ked.kernel("quintic", "mass", "world", L=0.3)
    with pytest.raises(ValueError, match="element: unknown element 'octic'"):
        ked.kernel("octic", "mass", L=0.3)
    with pytest.raises(ValueError, match=r"for these inputs \(is L = 0\?\)"):
        ked.kernel("quintic", "stiffness", L=0.0, EI=1.0)
    with pytest.raises(ValueError, match="transverse continuity must be 1..=8, got 9"):
        ked.derive(9)
