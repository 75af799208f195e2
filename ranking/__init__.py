"""Quality of fixture configurations: worst-case contact forces (SPEC section 4).

Two paths compute the same metrics:

- :mod:`ranking.fast`: exact closed forms for four frictionless contacts, vectorised
  over all configurations at once;
- :mod:`ranking.conic`: linear (with friction, conic) programs solved by Clarabel,
  batched (``tests/dpp.py`` checks them one at a time through cvxpy).

:mod:`ranking.contacts` turns an enumeration result (SPEC 8) into contact arrays,
:mod:`ranking.task` reads task wrenches and :mod:`ranking.metrics` puts it together.
This package reads no store and starts no jobs: arrays and dictionaries in and out.
Import from the modules: the package itself loads nothing (``ranking.options`` must stay
cheap for a command line's choices; the solvers load with the modules that use them).
"""
