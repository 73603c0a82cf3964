"""Motion to follow: minimum-jerk foot paths (``trajectory``) and recorded gait as pinleg postures (``gait``)."""
