"""How the workspace's processes run and stop: :func:`run_node`, the ``main()`` of every
node; :class:`StopRequest`, a stop signal remembered for a process that spins its own loop;
and :mod:`grasp_runtime.processes` for installed executables run as children."""

from grasp_runtime.node_main import run_node, stopped_by_signal
from grasp_runtime.stop_request import StopRequest, StopRequestedError

__all__ = ['StopRequest', 'StopRequestedError', 'run_node', 'stopped_by_signal']
