"""The paper's robot experiments on the simulated Panda, run by ``sdsrm-sim``.

- :mod:`app.experiments.stacking`    the stacking demonstrations, designed as a person gives them
- :mod:`app.experiments.experiment`  ``sdsrm-sim stack``: the stacking runs (original, moved, rotated rack, push)
- :mod:`app.experiments.drilling`    ``sdsrm-sim drill``: the drilling task and its load
- :mod:`app.experiments.far_starts`  ``sdsrm-sim far-starts``: starts far from every demonstration
- :mod:`app.experiments.cli`         the ``sdsrm-sim`` command

They run skills on :mod:`app.robot` through its one skill runner, as the teaching app does.
"""
