"""The synthetic population's fit: calibrating it to the paper's results.

``calibrate`` (``vsrc study calibrate``, ``docs/calibration.md``) simulates the
paper's study with candidate populations (:mod:`vsrc.study.simulate`), scores each
against the paper's findings (:mod:`vsrc.analysis`) with Optuna, and validates the
best on seeds it never fitted. It sits above the running and the analysis of a study,
which it uses both. The population itself, the distribution a study draws its
subjects from, is :mod:`vsrc.pilots.population`; how a simulated subject answers its
questionnaires is :mod:`vsrc.study.simquest`.
"""
