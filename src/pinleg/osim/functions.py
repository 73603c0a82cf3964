"""OpenSim's one-argument functions, each read into one exact form: a piecewise polynomial.

A :class:`Piecewise` holds K breaks b_0 < ... < b_{K-1} and K + 1 pieces; piece j, with origin o_j and
coefficients c_j0..c_jD (ascending powers), holds where x <= b_j and x > b_{j-1} (piece 0: x <= b_0; piece K:
x > b_{K-1}), and there f(x) = sum_k c_jk (x - o_j)^k. Every function OpenSim evaluates as such a polynomial is
exact in value and derivative this way, its extrapolation included:

- ``Constant``: one piece, c.
- ``LinearFunction`` (coefficients slope a, intercept b): one piece, a x + b.
- ``PolynomialFunction`` (coefficients from the highest power down): one piece.
- ``SimmSpline`` (and its old names ``NaturalCubicSpline``, ``natCubicSpline``): OpenSim's cubic through the
  points, its end conditions from divided differences (``SimmSpline::calcCoefficients``); outside the points a
  straight line with the end slope.
- ``PiecewiseLinearFunction``: straight lines between the points, continued with the end slopes.
- ``MultiplierFunction``: its inner function times ``scale``.
- ``GCVSpline``: the natural interpolating spline OpenSim fits (:mod:`pinleg.osim.gcvspline`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from .xmlvalues import Source, child_float, child_numbers

#: OpenSim's smallest interval between spline points (``TINY_NUMBER`` of SimmMacros.h)
TINY_NUMBER = 1e-7
#: the names of the function elements this module reads
FUNCTION_TAGS = ("Constant", "LinearFunction", "PolynomialFunction", "SimmSpline", "NaturalCubicSpline",
                 "natCubicSpline", "PiecewiseLinearFunction", "MultiplierFunction", "GCVSpline")


#: OpenSim's other function types (read as unsupported, never skipped)
OTHER_FUNCTIONS = ("Sine", "StepFunction", "PiecewiseConstantFunction", "ExpressionBasedFunction",
                   "MultivariatePolynomialFunction", "FunctionAdapter")


class Piecewise(NamedTuple):
    """A piecewise polynomial: ``breaks`` (K,), ``origins`` (K+1,), ``coeffs`` (K+1, D+1) ascending powers,
    ``kind`` the OpenSim element it was read from."""

    breaks: np.ndarray
    origins: np.ndarray
    coeffs: np.ndarray
    kind: str

    @property
    def is_constant(self) -> bool:
        """True when the function does not depend on its argument."""
        return bool(np.all(self.coeffs[:, 1:] == 0.0)) and bool(np.all(self.coeffs[:, 0] == self.coeffs[0, 0]))

    def scaled(self, factor: float) -> Piecewise:
        """The function times ``factor``."""
        return self._replace(coeffs=self.coeffs * factor)

    def __call__(self, x: float) -> float:
        return evaluate(self, x)[0]


def constant(value: float, kind: str = "Constant") -> Piecewise:
    """f(x) = value."""
    return Piecewise(np.zeros(0), np.zeros(1), np.array([[float(value)]]), kind)


def polynomial(descending: np.ndarray, kind: str = "PolynomialFunction") -> Piecewise:
    """One polynomial, its coefficients from the highest power down."""
    coeffs = np.asarray(descending, dtype=float)[::-1].copy()
    if coeffs.size == 0:
        coeffs = np.zeros(1)
    return Piecewise(np.zeros(0), np.zeros(1), coeffs[None, :], kind)


def _with_ends(x: np.ndarray, inner: np.ndarray, left: np.ndarray, right: np.ndarray, kind: str) -> Piecewise:
    """Pieces about the points x: ``inner`` (n-1, D+1) about x[:-1], the two extrapolations about x[0], x[-1]."""
    origins = np.concatenate([[x[0]], x[:-1], [x[-1]]])
    coeffs = np.vstack([left[None, :], inner, right[None, :]])
    return Piecewise(x.copy(), origins, coeffs, kind)


def simm_spline(x: np.ndarray, y: np.ndarray, kind: str = "SimmSpline") -> Piecewise:
    """OpenSim's SimmSpline through (x, y): the cubic of ``SimmSpline::calcCoefficients``, continued outside
    the points by the end tangents. Fewer than 2 points: a constant (1 point) as OpenSim's own copy does."""
    n = x.size
    if n == 1:
        return constant(float(y[0]), kind)
    b, c, d = _simm_coefficients(x, y)
    inner = np.stack([y[:-1], b[:-1], c[:-1], d[:-1]], axis=1)
    zero = np.zeros(2)
    left = np.concatenate([[y[0], b[0]], zero])
    right = np.concatenate([[y[-1], b[-1]], zero])
    return _with_ends(x, inner, left, right, kind)


def _simm_coefficients(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """b, c, d of SimmSpline::calcCoefficients (a line for two points), operation for operation."""
    n = x.size
    b, c, d = np.zeros(n), np.zeros(n), np.zeros(n)
    if n == 2:
        t = max(TINY_NUMBER, x[1] - x[0])
        b[:] = (y[1] - y[0]) / t
        return b, c, d
    nm1, nm2 = n - 1, n - 2
    d[0] = max(TINY_NUMBER, x[1] - x[0])
    c[1] = (y[1] - y[0]) / d[0]
    for i in range(1, nm1):
        d[i] = max(TINY_NUMBER, x[i + 1] - x[i])
        b[i] = 2.0 * (d[i - 1] + d[i])
        c[i + 1] = (y[i + 1] - y[i]) / d[i]
        c[i] = c[i + 1] - c[i]
    b[0], b[nm1], c[0], c[nm1] = -d[0], -d[nm2], 0.0, 0.0
    if n > 3:
        _simm_end_conditions(x, b, c, d)
    for i in range(1, n):
        t = d[i - 1] / b[i - 1]
        b[i] -= t * d[i - 1]
        c[i] -= t * c[i - 1]
    c[nm1] /= b[nm1]
    for j in range(nm1):
        i = nm2 - j
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
    b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1])
    for i in range(nm1):
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
        d[i] = (c[i + 1] - c[i]) / d[i]
        c[i] *= 3.0
    c[nm1] *= 3.0
    d[nm1] = d[nm2]
    return b, c, d


def _simm_end_conditions(x: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> None:
    """The third derivatives at the ends from divided differences (n > 3), in place."""
    n = x.size
    nm1, nm2 = n - 1, n - 2
    d31 = max(TINY_NUMBER, x[3] - x[1])
    d20 = max(TINY_NUMBER, x[2] - x[0])
    d1 = max(TINY_NUMBER, x[nm1] - x[n - 3])
    d2 = max(TINY_NUMBER, x[nm2] - x[n - 4])
    d30 = max(TINY_NUMBER, x[3] - x[0])
    d3 = max(TINY_NUMBER, x[nm1] - x[n - 4])
    c[0] = c[2] / d31 - c[1] / d20
    c[nm1] = c[nm2] / d1 - c[n - 3] / d2
    c[0] = c[0] * d[0] * d[0] / d30
    c[nm1] = -c[nm1] * d[nm2] * d[nm2] / d3


def piecewise_linear(x: np.ndarray, y: np.ndarray) -> Piecewise:
    """OpenSim's PiecewiseLinearFunction: lines between the points, the end slopes outside."""
    n = x.size
    if n == 1:
        return constant(float(y[0]), "PiecewiseLinearFunction")
    slopes = (y[1:] - y[:-1]) / np.maximum(TINY_NUMBER, x[1:] - x[:-1])
    inner = np.stack([y[:-1], slopes], axis=1)
    left = np.array([y[0], slopes[0]])
    right = np.array([y[-1], slopes[-1]])
    return _with_ends(x, inner, left, right, "PiecewiseLinearFunction")


def evaluate(fn: Piecewise, x: float) -> tuple[float, float]:
    """f(x) and f'(x) (the compiled kernel evaluates the same pieces the same way)."""
    j = int(np.searchsorted(fn.breaks, x, side="left"))
    h = x - fn.origins[j]
    value, slope = 0.0, 0.0
    coeffs = fn.coeffs[j]
    for k in range(coeffs.size - 1, -1, -1):
        slope = slope * h + value
        value = value * h + coeffs[k]
    return float(value), float(slope)


def _points(element: ET.Element, source: Source) -> tuple[np.ndarray, np.ndarray]:
    """The <x> and <y> of a spline or piecewise function: as many, at least one, x increasing."""
    x = child_numbers(element, "x", source)
    y = child_numbers(element, "y", source)
    if x.size != y.size or x.size == 0:
        raise source.error(f"<x> and <y> must hold as many numbers (at least one), got {x.size} and {y.size}")
    if np.any(np.diff(x) < 0.0):
        raise source.error("<x> must increase")
    return x, y


def read_function(element: ET.Element, source: Source) -> Piecewise:
    """The function an OpenSim function element describes (Constant, LinearFunction, ...)."""
    tag, src = element.tag, source.inside(element)
    if tag == "Constant":
        return constant(child_float(element, "value", src, 0.0))
    if tag == "LinearFunction":
        a, b = child_numbers(element, "coefficients", src, 2, np.array([1.0, 0.0]))
        return Piecewise(np.zeros(0), np.zeros(1), np.array([[b, a]]), tag)
    if tag == "PolynomialFunction":
        return polynomial(child_numbers(element, "coefficients", src, None, np.array([1.0])))
    if tag in ("SimmSpline", "NaturalCubicSpline", "natCubicSpline"):
        return simm_spline(*_points(element, src), kind="SimmSpline")
    if tag == "PiecewiseLinearFunction":
        return piecewise_linear(*_points(element, src))
    if tag == "MultiplierFunction":
        return _multiplier(element, src)
    if tag == "GCVSpline":
        from .gcvspline import gcv_spline

        return gcv_spline(element, src)
    raise src.error(f"function type '{tag}' is not supported (pinleg reads {', '.join(FUNCTION_TAGS)})")


def _multiplier(element: ET.Element, source: Source) -> Piecewise:
    """A MultiplierFunction: its one inner function (inside <function>) times <scale>."""
    inner = element.find("function")
    members = [] if inner is None else list(inner)
    if len(members) != 1:
        raise source.error("a MultiplierFunction needs one function inside its <function>")
    scale = child_float(element, "scale", source, 1.0)
    return read_function(members[0], source).scaled(scale)._replace(kind="MultiplierFunction")


def function_child(element: ET.Element, source: Source, tag: str = "function") -> Piecewise | None:
    """The function held by ``element``: inside a ``<tag>`` child (OpenSim 3 and 4 style) or an element
    named ``tag`` (``<LinearFunction name="function">``, OpenSim 4); None when there is none."""
    holder = element.find(tag)
    if holder is not None and len(holder) > 0:
        return read_function(holder[0], source)
    for child in element:
        if child.get("name") == tag and child.tag not in ("coordinates", "axis"):
            return read_function(child, source)
    for child in element:  # OpenSim also takes the function element unnamed
        if child.tag in FUNCTION_TAGS or child.tag in OTHER_FUNCTIONS:
            return read_function(child, source)
    return None
