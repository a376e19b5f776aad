"""The robot side of sdsrm: a simulated Franka Panda, the paper's robot experiments, and the
teaching app in the browser. Three layers, each a package:

- :mod:`app.robot`        the robot runtime: the Panda built from one URDF for MuJoCo and the
  browser, the Cartesian impedance controller, the simulation, the demonstration recorder and
  the one skill runner that steps any skill at its rate with feedback (no viser)
- :mod:`app.experiments`  the paper's robot experiments on that runtime (``sdsrm-sim``)
- :mod:`app.teaching`     the teaching app (``sdsrm-app``): plain classes tests drive without a
  browser (demos on disk, saved skills, recording, training, playback, the session and its
  modes) and the thin Viser layer :mod:`app.teaching.ui`

Quaternions are ``(w, x, y, z)`` everywhere.
"""
