"""OpenSim's GCVSpline as OpenSim 4 evaluates it.

OpenSim does not evaluate a GCVSpline from the coefficients in the file: it fits Simbody's spline again from
<x>, <y> and <error_variance> (``SplineFitter::fitFromErrorVariance``, Woltring's GCVSPL, unit weights). With
an error variance of 0 (OpenSim's default) that fit is the natural interpolating spline of degree 2m - 1
(m = half_order): through every point, derivatives m..2m-2 zero at both ends, and continued outside the points
by the polynomial of degree m - 1 that matches it at the end (GCVSPL's ``splder``). pinleg builds that spline
exactly; a smoothing GCVSpline (error variance other than 0) is a :class:`ModelError`, since its fit depends on
GCVSPL's search for the smoothing parameter.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
from scipy.interpolate import make_interp_spline

from .functions import Piecewise
from .xmlvalues import Source, child_float, child_numbers


def natural_spline(x: np.ndarray, y: np.ndarray, half_order: int) -> Piecewise:
    """The natural interpolating spline of degree 2 half_order - 1 through (x, y), continued by degree
    half_order - 1 outside [x_0, x_{n-1}], as pieces about each point."""
    m = half_order
    degree = 2 * m - 1
    if m == 1:
        spline = make_interp_spline(x, y, k=1)
    else:
        ends = [(j, 0.0) for j in range(m, 2 * m - 1)]
        spline = make_interp_spline(x, y, k=degree, bc_type=(ends, ends))
    factorials = np.array([math.factorial(j) for j in range(degree + 1)], dtype=float)
    inner = np.array([[float(spline(xi, nu=j)) for j in range(degree + 1)] for xi in x[:-1]]) / factorials
    left = np.zeros(degree + 1)
    right = np.zeros(degree + 1)
    for j in range(m):
        left[j] = float(spline(x[0], nu=j)) / factorials[j]
        right[j] = float(spline(x[-1], nu=j, extrapolate=True)) / factorials[j]
    origins = np.concatenate([[x[0]], x[:-1], [x[-1]]])
    return Piecewise(x.copy(), origins, np.vstack([left[None, :], inner, right[None, :]]), "GCVSpline")


def gcv_spline(element: ET.Element, source: Source) -> Piecewise:
    """A <GCVSpline>: half_order 1-4 (degree 1, 3, 5, 7), at least 2 half_order strictly increasing points,
    error_variance 0."""
    half_order = int(child_float(element, "half_order", source, 0.0))
    if not 1 <= half_order <= 4:
        raise source.error(f"<half_order> must be 1 to 4 (degree 1, 3, 5 or 7), got {half_order}")
    variance = child_float(element, "error_variance", source, 0.0)
    if variance != 0.0:
        raise source.error(f"a smoothing GCVSpline (error_variance {variance}) is not supported: pinleg reads the "
                           "interpolating one (error_variance 0)")
    x = child_numbers(element, "x", source)
    y = child_numbers(element, "y", source)
    if x.size != y.size or x.size < 2 * half_order:
        raise source.error(f"<x> and <y> must hold as many numbers, at least {2 * half_order} for half_order "
                           f"{half_order}; got {x.size} and {y.size}")
    if np.any(np.diff(x) <= 0.0):
        raise source.error("<x> must increase strictly")
    return natural_spline(x, y, half_order)
