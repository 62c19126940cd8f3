"""report.md: the figures of a run as Markdown tables, checked against the project's targets."""

from __future__ import annotations

from collections.abc import Sequence

from grasp_bringup.reporting.machine_load import describe, short

# The targets of issue 8 (what the report must show on the build machine).
TARGET_BOUNDARY_PX = 1.0
TARGET_IOU = 0.90
TARGET_CONTACT_FRAMES = 1
TARGET_FPS = 30.0
TARGET_FPS_TOLERANCE = 0.5  # the camera's own clock jitters around its 30 Hz
TARGET_LATENCY_MS = 20.0


def _fmt(value, digits: int = 2, unit: str = '') -> str:
    if value is None:
        return 'n/a'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.{digits}f}{unit}'
    return f'{value}{unit}'


def cell(text: object) -> str:
    """Text for a Markdown table cell: a pair name's ``|`` would end the cell."""
    return str(text).replace('|', '\\|')


def _mark(ok: bool | None) -> str:
    return {True: 'met', False: '**not met**', None: 'n/a'}[ok]


def targets(figures: dict) -> list[tuple[str, str, str, bool | None]]:
    """(target, required, measured, met) for every target of the project."""
    rows = []
    tracking = figures.get('tracking', {})
    errors = [t['boundary_px_mean'] for t in tracking.values() if t['boundary_px_mean'] is not None]
    ious = [t['iou_mean'] for t in tracking.values() if t['iou_mean'] is not None]
    worst_error = max(errors) if errors else None
    worst_iou = min(ious) if ious else None
    complete = bool(tracking) and len(errors) == len(tracking)
    rows.append(('mean boundary error, every object', f'≤ {TARGET_BOUNDARY_PX:g} px',
                 f'{_fmt(worst_error, 3)} px (worst object)',
                 None if worst_error is None else complete and worst_error <= TARGET_BOUNDARY_PX))
    rows.append(('mean IoU, every object', f'≥ {TARGET_IOU:.2f}',
                 f'{_fmt(worst_iou, 3)} (worst object)',
                 None if worst_iou is None else complete and worst_iou >= TARGET_IOU))
    delays = figures.get('contact_delay_frames', {})
    known = [abs(d) for d in delays.values() if d is not None]
    worst = max(known) if known else None
    rows.append(('contact detected within one frame of the true contact',
                 f'delay of at most {TARGET_CONTACT_FRAMES} frame, either way',
                 ', '.join(f'{p}: {_fmt(d)}' for p, d in delays.items()) or 'no true contact',
                 None if not delays else (None not in delays.values()
                                          and worst <= TARGET_CONTACT_FRAMES)))
    fps, dropped = figures.get('fps'), figures.get('dropped_frames')
    rows.append(('loop at the camera rate', f'{TARGET_FPS:g} Hz', f'{_fmt(fps)} Hz',
                 None if fps is None else fps >= TARGET_FPS - TARGET_FPS_TOLERANCE))
    rows.append(('no dropped frames', '0', _fmt(dropped),
                 None if dropped is None else dropped == 0))
    latency = figures.get('latency_ms', {}).get('median')
    rows.append(('end-to-end latency, image stamp to valve command, median',
                 f'≤ {TARGET_LATENCY_MS:g} ms', f'{_fmt(latency)} ms',
                 None if latency is None else latency <= TARGET_LATENCY_MS))
    return rows


def targets_table(figures: dict) -> list[str]:
    lines = ['| target | required | measured | |', '|---|---|---|---|']
    lines += [f'| {cell(t)} | {cell(r)} | {cell(m)} | {_mark(ok)} |'
              for t, r, m, ok in targets(figures)]
    return lines


def scenario_markdown(name: str, figures: dict, details: dict, meta: dict,
                      pictures: dict[str, str], snapshots: Sequence[tuple[str, str]],
                      video: str | None, video_note: str) -> str:
    """The report of one scenario's bag."""
    rate, latency = details['rate'], details['latency']
    lines = [f'# Run report: {name}', '']
    lines += [f'- bag: `{meta["bag"]}` ({meta["duration_s"]:.1f} s recorded, '
              f'{meta["messages"]} messages)']
    if meta.get('seed') is not None:
        lines.append(f'- scenario `{figures.get("scenario") or name}`, seed {meta["seed"]}')
    outcome = 'success' if figures['success'] else 'FAILED'
    lines.append(f'- result: **{outcome}**, the supervisor ended `{figures["final_phase"]}`'
                 + (f': {meta["final_reason"]}' if meta.get('final_reason') else ''))
    if meta.get('camera_topic'):
        lines.append(f'- camera frames: `{meta["camera_topic"]}` ({meta["camera_frames"]})')
    lines.append(f'- {describe(figures.get("load"))}')
    lines += ['', '## Targets', '', *targets_table(figures), '']
    lines += ['## Phases', '', '| phase | ok | seconds | attempts | entered | how it ended |',
              '|---|---|---|---|---|---|']
    for row in details['phases']:
        lines.append(f'| {row["name"]} | {_fmt(row["ok"])} | {row["seconds"]:.2f} | '
                     f'{row["attempts"]} | {row["entered"]} | {cell(row["reason"])} |')
    lines += ['', '## Tracking against ground truth', '',
              'From the start of the first task on (the snakes settle onto the outlines before '
              'it); boundary error = mean distance of the snake points to the true outline; '
              'outward = the same with a sign, positive where the points lie outside the truth '
              '(a snake sitting wide makes two snakes touch before their objects do).', '',
              '| object | IoU mean | IoU min | boundary px mean | boundary px p95 | outward px | '
              'frames | frames without a snake |', '|---|---|---|---|---|---|---|---|']
    for obj, t in details['tracking'].items():
        lines.append(f'| {obj} | {_fmt(t["iou_mean"], 3)} | {_fmt(t.get("iou_min"), 3)} | '
                     f'{_fmt(t["boundary_px_mean"], 3)} | {_fmt(t.get("boundary_px_p95"), 3)} | '
                     f'{_fmt(t.get("boundary_px_outward_mean"), 3)} | '
                     f'{t["frames"]} | {t["frames_without_snake"]} |')
    lines += ['', '## Contact detection', '',
              f'True contact: the true outlines closer than {details["threshold_px"]:g} px (the '
              'supervisor\'s contact threshold); detected: `/contacts` below it. Delay in frames, '
              'positive = detected late, negative = the snakes touched first.', '',
              '| pair | onset frame | delay (frames) | true distance at detection (px) |',
              '|---|---|---|---|']
    for pair, rows in details['contact_onsets'].items():
        for row in rows:
            lines.append(f'| {cell(pair)} | {row["frame"]} | {_fmt(row["delay_frames"])} | '
                         f'{_fmt(row["true_distance_at_detection_px"], 3)} |')
    if not details['contact_onsets']:
        lines.append('| (no pair came into true contact) | | | |')
    source = ('received by the demo\'s probe (middleware receipt time)'
              if details['latency_source'] == 'probe' else
              'received by the recorder (an upper bound: it includes the recorder\'s own delay)')
    lines += ['', '## Rate and latency', '',
              f'- frames processed by the tracker: {rate["frames_processed"]}; camera frames '
              f'recorded: {rate["camera_frames"]}; rate {_fmt(rate["fps"])} Hz '
              f'(camera {_fmt(rate["camera_fps"])} Hz, longest gap between camera frames '
              f'{_fmt(rate.get("camera_max_gap_ms"), 1)} ms); dropped (never processed): '
              f'{_fmt(rate["dropped_frames"])}',
              f'- end-to-end latency, image stamp to valve command, {source}: median '
              f'{_fmt(latency["command"]["median"])} ms, p95 {_fmt(latency["command"]["p95"])} ms '
              f'({latency["command"]["samples"]} commands)',
              f'- under this {describe(figures.get("load"))}', '',
              '| stage (recorder receipt − image stamp) | median ms | p95 ms | messages |',
              '|---|---|---|---|']
    for stage, label in (('recorder', 'ground truth (the recorder\'s own delay)'),
                         ('snakes', 'snakes'), ('contacts', 'contacts'),
                         ('command_recorder', 'valve command')):
        s = latency[stage]
        lines.append(f'| {label} | {_fmt(s["median"])} | {_fmt(s["p95"])} | {s["samples"]} |')
    if latency['contacts_probe']['samples']:
        lines += ['', '| stage (probe: middleware receipt − image stamp) | median ms | p95 ms | '
                  'messages |', '|---|---|---|---|']
        for stage, label in (('contacts_probe', 'contacts'), ('command', 'valve command')):
            s = latency[stage]
            lines.append(f'| {label} | {_fmt(s["median"])} | {_fmt(s["p95"])} | '
                         f'{s["samples"]} |')
    for title, key in (('Phase timeline', 'timeline'),
                       ('Distances per pair and chamber pressures', 'distances'),
                       ('Tracking over time', 'tracking')):
        if key in pictures:
            lines += ['', f'## {title}', '', f'![{title}]({pictures[key]})']
    lines += ['', '## Snapshots at each phase change', '',
              'Snakes as the tracker draws them, ground truth in magenta.', '']
    if 'sheet' in pictures:
        lines += [f'![snapshots]({pictures["sheet"]})', '']
    lines += [f'- [{caption}]({file})' for caption, file in snapshots] or ['(no images recorded)']
    lines += ['', '## Video', '']
    lines.append(f'[{video}]({video}): {video_note}' if video else video_note)
    if meta.get('notes'):
        lines += ['', '## Notes on the bag', '', *(f'- {n}' for n in meta['notes'])]
    return '\n'.join(lines) + '\n'


def summary_markdown(combined: dict, scenarios: Sequence[tuple[str, str]]) -> str:
    """The report of several scenarios: the pooled figures and a link to each."""
    ends = ', '.join(f'{name}: {"done" if f["success"] else f["final_phase"]}'
                     for name, f in combined['scenarios'].items())
    lines = ['# Demo report', '',
             f'Result: **{"success" if combined["success"] else "FAILED"}** ({ends})',
             '', f'- {describe(combined.get("load"))}'
             + (' (the first scenario\'s start, the last one\'s end; each scenario\'s in the '
                'table below)' if combined.get('load') else ''),
             '', '## Targets (all scenarios together)', '', *targets_table(combined), '',
             '## Figures per scenario', '', *figures_table(combined), '',
             '## Reports', '']
    lines += [f'- [{name}]({link})' for name, link in scenarios]
    return '\n'.join(lines) + '\n'


def figures_table(combined: dict) -> list[str]:
    """One row per scenario: phases, tracking, contact delay, rate, latency."""
    lines = ['| scenario | result | phases: seconds (attempts) | IoU mean (worst object) | '
             'boundary px mean (worst object) | contact delay (frames) | fps | dropped | '
             'latency median / p95 ms | load, 1 min: start → end |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for name, f in combined['scenarios'].items():
        phases = ', '.join(f'{p["name"]} {p["seconds"]:.1f} s'
                           + (f' ({p["attempts"]})' if p['attempts'] > 1 else '')
                           + ('' if p['ok'] else ' ✗') for p in f['phases'])
        ious = [t['iou_mean'] for t in f['tracking'].values() if t['iou_mean'] is not None]
        errors = [t['boundary_px_mean'] for t in f['tracking'].values()
                  if t['boundary_px_mean'] is not None]
        delays = ', '.join(f'{p} {_fmt(d)}' for p, d in f['contact_delay_frames'].items())
        lines.append(f'| {name} | {"done" if f["success"] else f["final_phase"]} | {phases} | '
                     f'{_fmt(min(ious) if ious else None, 3)} | '
                     f'{_fmt(max(errors) if errors else None, 3)} | {cell(delays or "n/a")} | '
                     f'{_fmt(f["fps"])} | {_fmt(f["dropped_frames"])} | '
                     f'{_fmt(f["latency_ms"]["median"])} / {_fmt(f["latency_ms"]["p95"])} | '
                     f'{short(f.get("load"))} |')
    return lines
