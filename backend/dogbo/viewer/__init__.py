"""The 3-D view: a trial's simulated gait (or its robot run) replayed in viser, a scene for each browser, served
through the service's own port behind its sign-in."""
