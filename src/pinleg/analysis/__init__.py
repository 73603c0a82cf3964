"""What a result is worth: the workspace and reachability (``workspace``), the comfort index (``comfort``) and
human realism against recorded gait (``realism``)."""
