"""The demo keeps its newest runs and removes older ones, never anything it did not make.

Nine ``make demo`` runs left 6.2 GB under ``runs/``.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from grasp_bringup import demo
from grasp_bringup.run_layout import (
    DEFAULT_KEEP_RUNS,
    demo_runs,
    directory_size,
    new_run_directory,
    prune_runs,
    runs_to_remove,
)


def make_run(root: Path, name: str, size: int = 1000) -> Path:
    """A run directory as the demo leaves it: its log and a bag of ``size`` bytes."""
    run = root / name
    (run / 'touch' / 'bag').mkdir(parents=True)
    (run / 'demo.log').write_text('demo: run\n')
    (run / 'touch' / 'bag' / 'bag_0.mcap').write_bytes(b'\0' * size)
    return run


def test_the_newest_runs_are_kept_in_the_order_of_their_names():
    names = ['20250101-120000', '20250101-120000-2', '20250101-120000-10', '20241231-235959',
             '20250102-000000', 'latest', 'notes', 'launch-20250103-000000-touch',
             '20250101-1200', '20250101-120000-x']
    assert runs_to_remove(names, 3) == ['20241231-235959', '20250101-120000']
    assert runs_to_remove(names, 10) == []
    assert runs_to_remove(names, 1) == ['20241231-235959', '20250101-120000',
                                        '20250101-120000-2', '20250101-120000-10']
    assert runs_to_remove(names, 0) == []  # 0: keep every run
    with pytest.raises(ValueError, match='keep -1'):
        runs_to_remove(names, -1)


def test_pruning_removes_only_the_demos_older_runs(tmp_path):
    root = tmp_path / 'runs'
    runs = [make_run(root, f'2025010{day}-120000', size=1000 * day) for day in range(1, 8)]
    (root / 'latest').symlink_to(runs[-1].name)
    # what the demo did not make, even where it looks like a run
    (root / 'notes').mkdir()
    (root / 'notes' / 'demo.log').write_text('mine')
    (root / '20240101-000000').mkdir()  # a run's name, but no demo.log
    (root / '20240102-000000').write_text('a file')
    outside = make_run(tmp_path, 'elsewhere')
    (root / '20240103-000000').symlink_to(outside)  # a run's name, a link out of runs/
    (root / 'launch-20240104-000000-touch' / 'bag').mkdir(parents=True)
    removed = prune_runs(root, 3, current=runs[-1])
    assert [(path.name, size) for path, size in removed] == [
        (f'2025010{day}-120000', 1000 * day + len('demo: run\n')) for day in range(1, 5)]
    assert [p.name for p in demo_runs(root)] == [r.name for r in runs[-3:]]
    for kept in ('notes', '20240101-000000', '20240102-000000', '20240103-000000',
                 'launch-20240104-000000-touch', 'latest'):
        assert os.path.lexists(root / kept), kept
    assert (outside / 'demo.log').is_file()
    assert (root / 'latest').resolve() == runs[-1].resolve()
    assert prune_runs(root, 3, current=runs[-1]) == []  # nothing more to do
    assert prune_runs(tmp_path / 'missing', 3) == []


def test_the_run_in_progress_stays_even_if_its_name_sorts_first(tmp_path):
    root = tmp_path / 'runs'
    for day in range(2, 5):
        make_run(root, f'2025010{day}-120000')
    current = make_run(root, '20250101-120000')  # the clock was set back
    removed = prune_runs(root, 2, current=current)
    assert [path.name for path, _ in removed] == ['20250102-120000']
    assert current.is_dir()


def test_sizes_count_files_and_not_what_links_point_at(tmp_path):
    run = make_run(tmp_path, 'run', size=5000)
    (run / 'link').symlink_to(tmp_path)  # would count everything twice if followed
    assert directory_size(run) == 5000 + len('demo: run\n')


def test_the_demo_keeps_five_runs_unless_told_and_refuses_a_negative_count(capsys):
    assert demo.parser().parse_args([]).keep_runs == DEFAULT_KEEP_RUNS == 5
    assert demo.parser().parse_args(['--keep-runs', '0']).keep_runs == 0
    with pytest.raises(SystemExit):
        demo.parser().parse_args(['--keep-runs', '-2'])
    assert 'must be 0 or positive' in capsys.readouterr().err


def test_a_new_run_directory_is_what_pruning_counts_as_a_run(tmp_path):
    run = new_run_directory(tmp_path)
    (run / 'demo.log').write_text('')
    assert demo_runs(tmp_path) == [run]
