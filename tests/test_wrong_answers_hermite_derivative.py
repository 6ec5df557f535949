"""Wrong answers a student might write for ``check.hermite_basis_derivative`` (lesson 03).

The checker must fail every wrong answer under the sub-test named here and pass
right answers written differently.
"""
import numpy as np
import pytest

from animlib import check, curves


def _right(t):
    return np.array([6 * t * t - 6 * t, 6 * t - 6 * t * t,
                     3 * t * t - 4 * t + 1, 3 * t * t - 2 * t])


WRONG = {
    "the basis itself, not its derivative": (lambda t: curves.hermite_basis(t), "ends"),
    "F1' sign slip (= F0')": (lambda t: _right(t) * [1, -1, 1, 1], "F0', F1'"),
    "F2' forgets the constant 1": (lambda t: _right(t) - [0, 0, 1, 0], "ends"),
    "F3' as 3t² − t": (lambda t: _right(t) + [0, 0, 0, t], "F2', F3'"),
    "tangent weights swapped": (lambda t: _right(t)[[0, 1, 3, 2]], "ends"),
    "F2' as 3t² − 2t + 1 (wrong middle term)": (lambda t: _right(t) + [0, 0, 2 * t, 0],
                                                 "F2', F3'"),
    "points swapped (F0' and F1')": (lambda t: _right(t)[[1, 0, 2, 3]], "F0', F1'"),
}


@pytest.mark.parametrize("name", WRONG)
def test_hermite_basis_derivative_wrong(name):
    fn, subtest = WRONG[name]
    result = check.hermite_basis_derivative(fn)
    assert not result.passed, result
    assert any(subtest in f for f in result.failed), (subtest, result.failed)


def test_hermite_basis_derivative_right():
    assert check.hermite_basis_derivative(_right).passed
    matrix = np.array([[0, 6, -6, 0], [0, -6, 6, 0], [0, 3, -4, 1], [0, 3, -2, 0]], float)
    assert check.hermite_basis_derivative(lambda t: matrix @ [t**3, t**2, t, 1]).passed
