"""Every OpenSim function type pinleg reads, against OpenSim's own evaluation (value and first derivative),
inside and outside the points; and the function errors."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import opensim
import pytest

from pinleg.errors import ModelError
from pinleg.osim.functions import evaluate, read_function
from pinleg.osim.xmlvalues import Source

opensim.Logger.removeFileSink()  # OpenSim would write opensim.log beside the models it loads

X = "-1.0 -0.4 0.1 0.5 0.9 1.6 2.0 2.3 2.9"
Y = "0.02 -0.01 0.03 0.05 0.0 -0.04 0.01 0.0 0.02"
FUNCTIONS = {
    "constant": "<Constant><value>0.37</value></Constant>",
    "linear": "<LinearFunction><coefficients>-1.5 0.25</coefficients></LinearFunction>",
    "polynomial": "<PolynomialFunction><coefficients>0.3 -1 2 0.5</coefficients></PolynomialFunction>",
    "simm_spline": f"<SimmSpline><x>{X}</x><y>{Y}</y></SimmSpline>",
    "simm_spline_3": "<SimmSpline><x>0 0.5 1.2</x><y>0.1 -0.2 0.4</y></SimmSpline>",
    "simm_spline_2": "<SimmSpline><x>0 0.5</x><y>0.1 -0.2</y></SimmSpline>",
    "natural_cubic": f"<NaturalCubicSpline><x>{X}</x><y>{Y}</y></NaturalCubicSpline>",
    "piecewise_linear": f"<PiecewiseLinearFunction><x>{X}</x><y>{Y}</y></PiecewiseLinearFunction>",
    "multiplier": f"<MultiplierFunction><function><SimmSpline><x>{X}</x><y>{Y}</y></SimmSpline></function>"
                  "<scale>-2.5</scale></MultiplierFunction>",
    "nested_multiplier": "<MultiplierFunction><function><MultiplierFunction><function><LinearFunction>"
                         "<coefficients>2 1</coefficients></LinearFunction></function><scale>3</scale>"
                         "</MultiplierFunction></function><scale>0.5</scale></MultiplierFunction>",
    **{f"gcv_{degree}": f"<GCVSpline><half_order>{(degree + 1) // 2}</half_order><error_variance>0</error_variance>"
                        f"<x>{X}</x><y>{Y}</y></GCVSpline>" for degree in (1, 3, 5, 7)},
}
#: inside, at, between and outside the points (OpenSim extrapolates each type its own way)
ARGUMENTS = np.concatenate([np.linspace(-2.0, 3.5, 57), [-1.0 + 1e-9, 2.9 - 1e-9, 0.3, 1.7]])


def opensim_function(xml, tmp_path):
    """OpenSim's object for the same XML, as OpenSim reads it from a file."""
    path = tmp_path / "function.xml"
    path.write_text(f'<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="40000">{xml}</OpenSimDocument>')
    return opensim.Function.safeDownCast(opensim.OpenSimObject.makeObjectFromFile(str(path)))


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_value_and_derivative_equal_opensim(name, tmp_path):
    xml = FUNCTIONS[name]
    ours = read_function(ET.fromstring(xml), Source("test", ""))
    theirs = opensim_function(xml, tmp_path)
    first = opensim.StdVectorInt([0])
    for x in ARGUMENTS:
        value, slope = evaluate(ours, float(x))
        arg = opensim.Vector(1, float(x))
        assert value == pytest.approx(theirs.calcValue(arg), abs=1e-12), (name, x)
        if np.min(np.abs(x - np.array(X.split(), dtype=float))) > 1e-6:  # a kink's slope is one-sided
            assert slope == pytest.approx(theirs.calcDerivative(first, arg), abs=1e-10), (name, x)


@pytest.mark.parametrize("xml, message", [
    ("<Sine><amplitude>1</amplitude></Sine>", "function type 'Sine' is not supported"),
    ("<SimmSpline><x>0 1 2</x><y>0 1</y></SimmSpline>", "as many numbers"),
    ("<SimmSpline><x>0 2 1</x><y>0 1 2</y></SimmSpline>", "must increase"),
    ("<LinearFunction><coefficients>1 zero</coefficients></LinearFunction>", "must be numbers"),
    ("<GCVSpline><half_order>3</half_order><error_variance>0.1</error_variance><x>0 1 2 3 4 5</x>"
     "<y>0 1 2 3 4 5</y></GCVSpline>", "smoothing GCVSpline"),
    ("<GCVSpline><half_order>3</half_order><x>0 1 2 3</x><y>0 1 2 3</y></GCVSpline>", "at least 6"),
    ("<MultiplierFunction><scale>2</scale></MultiplierFunction>", "needs one function"),
])
def test_bad_functions_are_model_errors(xml, message):
    with pytest.raises(ModelError, match=message):
        read_function(ET.fromstring(xml), Source("model.osim", "Model 'm'"))
