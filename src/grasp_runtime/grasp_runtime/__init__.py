"""How the workspace's processes run and stop: :func:`run_node`, the ``main()`` of every
node, and :mod:`grasp_runtime.processes` for installed executables run as children."""

from grasp_runtime.node_main import run_node

__all__ = ['run_node']
