"""demo: the paper's experiments closed-loop on the simulator.

    demo [--scenario touch|grasp_extract|slip|all|a,b] [--seed N] [--timeout S]
         [--output runs/] [--keep-runs 5] [--headless] [--record-raw] [--record-debug-image]
         [--compression lz4|zstd|none] [--recorder-nice N] [--vision one_process|separate]
         [--background-load N] [--no-report] [--no-video]

For each scenario (default: touch, then grasp_extract) it starts bag_record, camera (sim),
driver (sim) and vision_control (the snake tracker and the supervisor in one process; with
``--vision separate`` snake_tracker, contact_monitor and supervisor, each its own process) from
their installed executables with the YAML files of their packages and
``grasp_bringup/config/<scenario>.yaml``, watches ``/supervisor/phase`` until the supervisor
ends (done, failed, aborted) or the time-out, and stops every process (SIGINT, then SIGTERM,
then SIGKILL), on failure and Ctrl-C too. Then it writes the report of every scenario
(``report``) into ``runs/<timestamp>/``; ``runs/latest`` points at it, and runs beyond the
newest ``--keep-runs`` are removed. Exit status: 0 when the supervisor reported ``done`` in
every scenario, 1 when not, 2 bad arguments or a missing installation, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import sys
import time

from grasp_bringup.graph_options import OptionError, add_arguments, from_arguments
from grasp_bringup.plan import (
    SIGINT_TIMEOUT_S,
    STOP_STAGES,
    SUPERVISING,
    TERMINAL_PHASES,
    PlanError,
    ScenarioPlan,
    build_plan,
    graph_environment,
    scenario_names,
)
from grasp_bringup.processes import ExecutableNotFoundError, ProcessGroup, installed_executable
from grasp_bringup.reporting.bag_data import PROBE_FILE
from grasp_bringup.reporting.machine_load import (
    RUN_FILE,
    cpu_count,
    describe,
    load_average,
    load_record,
)
from grasp_bringup.run_layout import (
    DEFAULT_KEEP_RUNS,
    demo_runs,
    directory_size,
    megabytes,
    new_run_directory,
    point_latest,
    prune_runs,
)
from grasp_common.dds import graph_domain
from grasp_runtime import StopRequest, StopRequestedError
from grasp_runtime.background_load import start_busy_loops, stop_busy_loops
from grasp_runtime.cli_args import positive_number


class Console:
    """Prints to the terminal and to ``demo.log`` of the run."""

    def __init__(self) -> None:
        self._file = None

    def open(self, path: Path) -> None:
        self._file = open(path, 'a', encoding='utf-8')  # noqa: SIM115  closed in close()

    def __call__(self, text: str) -> None:
        print(text, flush=True)
        if self._file is not None:
            self._file.write(text + '\n')
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


say = Console()


def _share_of(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise PlanError(f'package {package} is not installed: run `make build` and source '
                        'install/setup.bash') from None


def _non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f'{text}: must be 0 or positive')
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='demo', description=__doc__.split('\n\n')[0])
    p.add_argument('--scenario', default=None,
                   help='touch, grasp_extract, slip, all, or a comma list '
                        '(default: touch, then grasp_extract)')
    p.add_argument('--seed', type=_non_negative_int, default=0,
                   help='0: the scenarios as written; N > 0: their randomised variant N')
    p.add_argument('--timeout', type=positive_number, default=120.0,
                   help='seconds a scenario may take before it counts as failed (default 120)')
    p.add_argument('--output', type=Path, default=Path('runs'),
                   help='where run directories go (default runs/); runs/latest is the newest')
    p.add_argument('--keep-runs', type=_non_negative_int, default=DEFAULT_KEEP_RUNS,
                   help='keep the newest N runs under --output, this one included, and remove '
                        'older ones (only directories the demo made); 0 keeps every run '
                        f'(default {DEFAULT_KEEP_RUNS})')
    p.add_argument('--headless', action='store_true', default=True,
                   help='no windows (the default and, here, the only mode): watch the report')
    add_arguments(p, {'look': ('both',)})
    p.add_argument('--background-load', type=_non_negative_int, default=0, metavar='N',
                   help='run N busy-loop processes (one core each) beside the graph, as other '
                   'work on a robot\'s computer would; the report states it (default 0)')
    p.add_argument('--no-report', action='store_true', help='record only, write no report')
    p.add_argument('--no-video', action='store_true', help='a report without debug.mp4 (faster)')
    p.add_argument('--linger', type=float, default=1.0,
                   help='seconds to keep recording after the supervisor ends (default 1)')
    return p


def _wait(executor, condition, timeout: float, stop: StopRequest) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        stop.raise_if_requested()
        if condition():
            return True
        executor.spin_once(timeout_sec=0.05)
    stop.raise_if_requested()
    return condition()


def run_scenario(plan: ScenarioPlan, out_dir: Path, context, timeout: float,
                 linger: float, stop: StopRequest, background_load: int = 0) -> dict:
    """Run one graph until the supervisor ends; stop it; what happened (also run.json).

    ``background_load``: busy-loop processes (one core each) started before the graph and
    stopped after it, the "robot's computer is never idle" of the figures.
    Ctrl-C and SIGTERM (recorded by ``stop``) end the wait between two spins: the graph is
    stopped and :class:`StopRequestedError` raised after that.
    """
    from grasp_bringup.supervisor_watch import SupervisorWatch
    from grasp_runtime import fastest_executor

    tag = f'[{out_dir.name}]'
    out_dir.mkdir(parents=True, exist_ok=True)
    group = ProcessGroup(out_dir / 'logs')
    watch = SupervisorWatch(context=context)
    executor, _ = fastest_executor(context, [watch])  # its probes take MessageInfo
    executor.add_node(watch)
    busy = start_busy_loops(background_load, timeout + 60.0, out_dir / 'logs')
    started = time.monotonic()
    load_at_start = load_average()
    outcome = {'scenario': plan.scenario, 'look': plan.options.look, 'run': out_dir.name,
               'seed': plan.seed, 'phase': None, 'reason': '',
               'seconds': None, 'problems': [], 'phases': [],
               'commands': {}, 'pids': {}, 'exit_codes': {}, 'objects': list(plan.objects)}
    reported = 0
    crashed: set[str] = set()
    commands = plan.commands(installed_executable)  # what the launch file starts, too

    def report_changes(force: bool = False) -> None:
        """Print each phase change once its reason is known (a status of that phase)."""
        nonlocal reported
        while reported < len(watch.changes):
            change = watch.changes[reported]
            if not (change.confirmed or force or reported + 1 < len(watch.changes)
                    or watch.clock() - change.seconds > 1.0):
                break
            say(f'{tag} {change.seconds:6.1f} s  {change.phase}'
                + (f': {change.reason}' if change.reason else ''))
            reported += 1

    try:
        for spec in plan.nodes:
            stop.raise_if_requested()
            if spec.name in SUPERVISING:
                # Every input of the loop is live and recorded before the run starts (the
                # tracker's status only when the tracker is a process of its own).
                def inputs_recorded(separate: bool = spec.name == 'supervisor') -> bool:
                    return watch.subscribed(plan.camera_topic, 'bag_record') and (
                        not separate or (watch.published('/snakes/status')
                                         and watch.subscribed('/snakes/status', 'bag_record')))

                ready = _wait(executor, inputs_recorded, 30.0, stop)
                if not ready:
                    outcome['problems'].append('the tracker or the recorder was not up after '
                                               f'30 s; starting {spec.name} anyway')
                    say(f'{tag} warning: {outcome["problems"][-1]}')
            command = commands[spec.name]
            outcome['commands'][spec.name] = command
            child = group.start(spec.name, command)
            outcome['pids'][spec.name] = child.pid
        say(f'{tag} graph started ({", ".join(s.name for s in plan.nodes)}), '
            f'objects {", ".join(plan.objects)}, seed {plan.seed}')
        deadline = started + timeout
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            stop.raise_if_requested()
            report_changes()
            if watch.phase in TERMINAL_PHASES:
                break
            for child in group.exited():
                if child.name not in crashed:
                    crashed.add(child.name)
                    problem = f'{child.name} exited with {child.returncode()}'
                    outcome['problems'].append(problem)
                    say(f'{tag} {problem} (log: {child.log_path})')
            if crashed & set(SUPERVISING):
                break
        else:
            outcome['problems'].append(f'no end within the time-out of {timeout:g} s '
                                       f'(phase {watch.phase})')
            say(f'{tag} {outcome["problems"][-1]}')
        if watch.phase in TERMINAL_PHASES:
            _wait(executor, lambda: False, linger, stop)  # the final frames into the bag
            report_changes()
    finally:  # a second Ctrl-C here changes nothing (``stop`` records the first): still stop
        outcome['load'] = load_record(load_at_start, load_average(), cpu_count(),
                                      background_load)
        running_for = time.monotonic() - started
        outcome['cpu_percent'] = {c.name: round(100 * c.cpu_seconds() / running_for, 1)
                                  for c in group.children if c.cpu_seconds() is not None}
        outcome['exit_codes'] = group.stop_all(STOP_STAGES, SIGINT_TIMEOUT_S)
        stop_busy_loops(busy)
        report_changes(force=True)
        executor.remove_node(watch)
        watch.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        outcome['phase'] = watch.phase
        outcome['reason'] = watch.reason
        outcome['seconds'] = round(time.monotonic() - started, 2)
        outcome['phases'] = [{'phase': c.phase, 'seconds': round(c.seconds, 3),
                              'reason': c.reason} for c in watch.changes]
        (out_dir / RUN_FILE).write_text(json.dumps(outcome, indent=2) + '\n')
        say(f'{tag} {describe(outcome["load"])}')
        probe = {'about': 'header stamp and middleware receipt time (ns) of the first message '
                          'of each stamp, received by the demo process',
                 'topics': {t: sorted([s, r] for s, r in received.items())
                            for t, received in watch.received.items()}}
        (out_dir / PROBE_FILE).write_text(json.dumps(probe) + '\n')
    left = [c.name for c in group.children if c.running()]
    if left:
        outcome['problems'].append(f'still running after stop: {", ".join(left)}')
    unclean = {name: code for name, code in outcome['exit_codes'].items()
               if code != 0 and name not in crashed}
    for name, code in unclean.items():
        how = 'was killed' if code == -signal.SIGKILL else f'exited with {code}'
        say(f'{tag} warning: {name} {how} when stopped (see {out_dir / "logs" / name}.log)')
    return outcome


def _run_scenarios(args: argparse.Namespace, scenarios: list[str], share_of: dict[str, Path],
                   run_dir: Path, stop: StopRequest, outcomes: list[dict]) -> None:
    """Each scenario in its own graph, in one ROS context of a free domain; each outcome is
    appended as it ends, so that an interrupted run keeps those before."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    with graph_domain() as domain:
        say(f'demo: run {run_dir} (scenarios {", ".join(scenarios)}, look {args.look}, '
            f'seed {args.seed}, '
            f'ROS_DOMAIN_ID {domain}, ROS_AUTOMATIC_DISCOVERY_RANGE '
            f'{os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]})')
        context = Context()
        rclpy.init(context=context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            for look in looks_of(args):
                options = from_arguments(args, {'look': look})
                for scenario in scenarios:
                    out_dir = run_dir / run_name(scenario, look)
                    plan = build_plan(scenario, args.seed, share_of.__getitem__,
                                      out_dir / 'bag', options)
                    outcomes.append(run_scenario(plan, out_dir, context, args.timeout,
                                                 args.linger, stop, args.background_load))
        finally:
            rclpy.try_shutdown(context=context)


def looks_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The looks to run each scenario in: ``--look both`` is flat, then realistic."""
    return ('flat', 'realistic') if args.look == 'both' else (args.look,)


def run_name(scenario: str, look: str) -> str:
    """A run's folder: the scenario's name, and the look's when it is not the flat one."""
    return scenario if look == 'flat' else f'{scenario}_{look}'


def _say_sizes(run_dir: Path, scenarios: list[str], root: Path) -> None:
    """What this run and the runs kept beside it take on disk."""
    parts = ', '.join(f'{name} {megabytes(directory_size(run_dir / name))} (bag '
                      f'{megabytes(directory_size(run_dir / name / "bag"))})'
                      for name in scenarios)
    say(f'demo: this run takes {megabytes(directory_size(run_dir))}'
        + (f': {parts}' if parts else ''))
    kept = demo_runs(root)
    sizes = [(path.name, directory_size(path)) for path in kept]
    say(f'demo: {root} holds {len(kept)} runs, {megabytes(sum(s for _, s in sizes))}: '
        + ', '.join(f'{name} {megabytes(size)}' for name, size in sizes))


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        for look in looks_of(args):  # a bad choice is an error before anything starts
            from_arguments(args, {'look': look})
        scenarios = scenario_names(args.scenario)
        share_of = {p: _share_of(p) for p in ('grasp_bringup', 'fma_sim_camera',
                                              'fma_gripper_driver', 'grasp_vision_snakes',
                                              'grasp_supervisor')}
        for package, exe in (('grasp_bags', 'bag_record'), ('fma_sim_camera', 'camera'),
                             ('fma_gripper_driver', 'driver'),
                             ('grasp_vision_snakes', 'snake_tracker'),
                             ('grasp_vision_snakes', 'contact_monitor'),
                             ('grasp_supervisor', 'supervisor'),
                             ('grasp_bringup', 'vision_control')):
            installed_executable(package, exe)
        environment = graph_environment(share_of.__getitem__, os.environ)
    except (PlanError, OptionError, ExecutableNotFoundError, ValueError) as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return 2
    os.environ.update(environment)
    run_dir = new_run_directory(args.output)
    point_latest(args.output, run_dir)
    say.open(run_dir / 'demo.log')
    removed = prune_runs(args.output, args.keep_runs, run_dir)
    if removed:
        say(f'demo: removed {len(removed)} older runs beyond --keep-runs {args.keep_runs} '
            f'({megabytes(sum(size for _, size in removed))}: '
            f'{", ".join(path.name for path, _ in removed)})')
    outcomes: list[dict] = []
    status = 1
    # Once interrupted, later signals are ignored to the exit (no report is written then).
    with StopRequest(keep_after_stop=True) as stop:
        try:
            _run_scenarios(args, scenarios, share_of, run_dir, stop, outcomes)
            stop.raise_if_requested()
            status = 0 if outcomes and all(o['phase'] == 'done' for o in outcomes) else 1
        except (KeyboardInterrupt, StopRequestedError) as why:
            say(f'demo: interrupted ({why or "SIGINT"}); every process was stopped')
            status = 130
        except PlanError as error:
            say(f'demo: error: {error}')
            status = 2
    if outcomes and not args.no_report and status != 130:
        try:
            from grasp_bringup.reporting.report import write_reports

            summary = write_reports([run_dir / o['run'] / 'bag' for o in outcomes],
                                    run_dir, video=not args.no_video, say=say, joint=True)
            say(f'demo: report {run_dir / "report.md"}')
            for line in summary:
                say(line)
        except KeyboardInterrupt:
            say(f'demo: interrupted while writing the report; the bags are in {run_dir}')
            status = 130
        except Exception as error:  # the run happened: say why its report did not
            say(f'demo: error: the report failed: {type(error).__name__}: {error}')
            status = status or 1
    for o in outcomes:
        say(f'demo: {o["run"]}: {o["phase"] or "no phase"} after {o["seconds"]} s'
            + (f' ({"; ".join(o["problems"])})' if o['problems'] else ''))
    _say_sizes(run_dir, [o['run'] for o in outcomes], args.output)
    say(f'demo: {"success" if status == 0 else "FAILED"} ({run_dir})')
    say.close()
    return status


if __name__ == '__main__':
    sys.exit(main())
