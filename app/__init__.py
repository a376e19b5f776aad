"""The SDS-RM teaching app: record, train and replay skills on a simulated Panda in the browser.

The logic lives in plain classes that tests drive without a browser:

- :mod:`app.storage`   demonstrations on disk (atomic, one file per demo, never overwritten)
- :mod:`app.skills`    trained skills on disk (model file, description with copies of its demos)
- :mod:`app.recorder`  kinesthetic-style sampling of the simulated end-effector pose
- :mod:`app.training`  a background training job around :class:`sdsrm.skill.PoseSkill`
- :mod:`app.playback`  the learned skill driving the simulated Panda under impedance control
- :mod:`app.session`   the shared, thread-safe app state and the real-time simulation loop

:mod:`app.ui` is the thin Viser layer on top, and :mod:`app.main` is the ``sdsrm-app`` command.
Quaternions are ``(w, x, y, z)`` everywhere.
"""
