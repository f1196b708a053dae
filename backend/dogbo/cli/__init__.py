"""The ``dogbo`` command line: the service and the simulator on this machine (``main``: serve, sim, tokens, backup),
the REST API for lab scripts (``lab``: ``dogbo study ...``, ``dogbo trial ...``), the robot's own logs (``logs``)."""
