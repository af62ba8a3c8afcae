"""The study: the paper's experiment and its alternatives, run in simulation.

A room of its own above the workflow core (docs/DESIGN.md section 1): it uses the engine
(:mod:`dmp_teach.dmp`), the robot factory (:mod:`dmp_teach.robots`) and the teaching session
(:mod:`dmp_teach.workflow`); the workflow never imports it, and it never imports the UI.

Modules
-------
:mod:`.trial`
    The paper's trial, written once (``paper_trial``), and its steps on the engine
    (``EngineSteps``: every method of the study on the same trial).
:mod:`.methods`, :mod:`.metrics`, :mod:`.outcomes`
    How each method makes its DMP; what an execution measures; what a trial records.
:mod:`.experiment`
    Trial specs, Wilson intervals, one run's results (``dmp-teach experiment``).
:mod:`.executors`
    Where the trials run: worker processes of this machine or Ray tasks (a local Ray or a
    cluster), one interface (``TrialExecutor``).
:mod:`.scripted`
    The same trial through the teaching session (``SessionSteps``, ``run_trial``: used by
    ``dmp-teach demo``) or on the engine with the paper's method (``engine_trial``), and the
    paper-style figures of a session's correction (``write_figures``).
:mod:`.report`
    ``report.md``, ``results.json`` and the study's figures.
"""
