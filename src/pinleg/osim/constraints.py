"""Constraints of an OpenSim model: the CoordinateCouplerConstraint (dependent = scale f(independent)) is
exact; a constraint that is not enforced is ignored; any other enforced constraint is a :class:`ModelError`."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import NamedTuple

from .functions import Piecewise, function_child
from .xmlvalues import Source, child_flag, child_float, child_names, child_text, objects


class Coupler(NamedTuple):
    """A CoordinateCouplerConstraint: ``dependent`` = ``function`` (already times the scale factor) of
    ``independent``; ``name`` the constraint's."""

    name: str
    dependent: str
    independent: str
    function: Piecewise


def enforced(element: ET.Element, source: Source) -> bool:
    """OpenSim 4's isEnforced (true by default), or the older isDisabled (false by default) negated."""
    if element.find("isEnforced") is not None:
        return child_flag(element, "isEnforced", source, True)
    return not child_flag(element, "isDisabled", source, False)


def read_constraints(model: ET.Element, source: Source) -> tuple[list[Coupler], list[str]]:
    """The couplers of the ConstraintSet, and the ignored (not enforced) constraints as 'Type name'."""
    couplers, ignored = [], []
    for element in objects(model.find("ConstraintSet")):
        src = source.inside(element)
        label = f"{element.tag} '{element.get('name', '')}'"
        if not enforced(element, src):
            ignored.append(f"{label} (not enforced)")
        elif element.tag == "CoordinateCouplerConstraint":
            couplers.append(read_coupler(element, src))
        else:
            raise src.error(f"{element.tag} is not supported (pinleg models CoordinateCouplerConstraint only); "
                            "set its isEnforced to false to ignore it")
    return couplers, ignored


def read_coupler(element: ET.Element, source: Source) -> Coupler:
    """One CoordinateCouplerConstraint with one independent coordinate."""
    independent = child_names(element, "independent_coordinate_names")
    dependent = child_text(element, "dependent_coordinate_name")
    if len(independent) != 1 or not dependent:
        raise source.error("a coupler needs one independent coordinate and a dependent one (pinleg does not "
                           f"read functions of {len(independent)} coordinates)")
    function = function_child(element, source, "coupled_coordinates_function")
    if function is None:
        raise source.error("<coupled_coordinates_function> is missing")
    scale = child_float(element, "scale_factor", source, 1.0)
    return Coupler(element.get("name", ""), dependent, independent[0], function.scaled(scale))
