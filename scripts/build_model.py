"""Write models/leg.urdf (pretty-printed, with the heel frame and the comfort elements) and models/leg.comfort.json
for the reference subject (Winter 2009, 1.75 m, 75 kg)."""

import json

from pinleg.io.atomic import write_atomic
from pinleg.model.anthropometry import (
    COMFORT_ZONES_DEG,
    REFERENCE_HEIGHT_M,
    REFERENCE_MASS_KG,
    build_leg_urdf,
    comfort_zones_rad,
)
from pinleg.model.leg import MODELS_DIR

write_atomic(MODELS_DIR / "leg.urdf", build_leg_urdf(REFERENCE_HEIGHT_M, REFERENCE_MASS_KG))
# the same zones as the URDF's <pinleg:comfort> elements, for tools that read the older sidecar file
comfort = {"source": "Table 2 of the paper (degrees converted to radians)", "comfort_zones_deg": COMFORT_ZONES_DEG,
           "comfort_zones_rad": comfort_zones_rad()}
write_atomic(MODELS_DIR / "leg.comfort.json", json.dumps(comfort, indent=2) + "\n")
print("wrote", MODELS_DIR / "leg.urdf", "and", MODELS_DIR / "leg.comfort.json")
