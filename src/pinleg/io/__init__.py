"""Files in and out: marker and path files (``readers``), laboratory to sagittal coordinates (``lab``), joint-angle
files (``jointfiles``), the leg as an OpenSim model (``opensim_model``) and whole-or-nothing writes (``atomic``)."""
