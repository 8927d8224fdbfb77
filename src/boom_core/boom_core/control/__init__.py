"""Redundancy-resolved control (paper sec. 2, eq. 3-4) as composed terms.

:class:`Controller` (:mod:`.controller`) assembles one step from small units: input checks
(:mod:`.inputs`), the task and its time scale (:mod:`.task`), the nullspace and scale terms
(:mod:`.terms`), eq. 3's KKT solve and SNS (:mod:`.redundancy`), the joint-limit box
(:mod:`.limits`), the status rule (:mod:`.status`) and the reference integration
(:mod:`.reference`); its parameters are :class:`ControllerParams` (:mod:`.params`).
"""
from boom_core.control.controller import ControlOutput, Controller
from boom_core.control.params import ControllerConfigError, ControllerParams
from boom_core.control.status import ControlStatus

__all__ = ['ControlOutput', 'ControlStatus', 'Controller', 'ControllerConfigError', 'ControllerParams']
