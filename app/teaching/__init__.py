"""The teaching app: record, train and replay skills on the simulated Panda in the browser.

- :mod:`app.teaching.storage`   demonstrations on disk (atomic, one file per demo, never overwritten)
- :mod:`app.teaching.demos`     the demo list of a session: add, rename, hide, delete, undo, import
- :mod:`app.teaching.skills`    trained skills on disk (model file, description with copies of its demos)
- :mod:`app.teaching.skill_library`  the skill in memory and the saved skills: train, save, load, rename, delete
- :mod:`app.teaching.recorder`  kinesthetic-style sampling of the simulated hand, pauses cut
- :mod:`app.teaching.training`  a background training job around :class:`sdsrm.skill.PoseSkill`
- :mod:`app.teaching.playback`  the learned skill driving the simulated Panda (through the robot's runner)
- :mod:`app.teaching.modes`     what each mode (idle, recording, training, playing) owns and does per step
- :mod:`app.teaching.session`   the facade every tab shares; :mod:`app.teaching.view` its read-only snapshots
- :mod:`app.teaching.loop`      the real-time loop thread
- :mod:`app.teaching.config`, :mod:`app.teaching.text`, :mod:`app.teaching.origin`: what a browser
  may send, how user text is shown, which pages may connect
- :mod:`app.teaching.ui`        the thin Viser layer; :mod:`app.teaching.main` the ``sdsrm-app`` command
"""
