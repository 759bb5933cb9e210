"""Identification of the rig's parameters from a bag (``identify``).

:mod:`~barrel_ros.core.identify.data` takes the bag's commands and measurements,
:mod:`~barrel_ros.core.identify.resimulate` re-simulates the plant open loop window by window,
:mod:`~barrel_ros.core.identify.fit` fits the chosen parameters with intervals and refuses a bag
that cannot determine them, :mod:`~barrel_ros.core.identify.report` writes the fitted rig file.
"""
