"""How long one World.step takes (physics + rendering), per scenario phase.

    python src/fma_sim_camera/bench/world_step.py

Prints the median and 95th percentile in ms for: fingers moving freely, fingers pressing
(contact solving every frame while the pressure ramps), and lifting the grasped bolt.
"""

from __future__ import annotations

import statistics
import time

from fma_sim_camera.world import World

DT = 1.0 / 30.0


def timed(world: World, inputs: list[tuple[dict[str, float], float]]) -> list[float]:
    times = []
    for pressures, z in inputs:
        start = time.perf_counter()
        world.step(DT, pressures, z)
        times.append(1000.0 * (time.perf_counter() - start))
    return times


def report(label: str, times: list[float]) -> None:
    times = sorted(times)
    p95 = times[int(0.95 * (len(times) - 1))]
    print(f'{label:34s} median {statistics.median(times):6.1f} ms   p95 {p95:6.1f} ms')


def main() -> None:
    world = World.from_scenario('touch')
    report('touch: free bending', timed(world, [({'finger1_a': p}, 0.0)
                                               for p in range(0, 100_000, 1000)]))
    report('touch: pressing on the block', timed(world, [({'finger1_a': p}, 0.0)
                                                        for p in range(115_000, 165_000, 500)]))
    world = World.from_scenario('grasp_extract')
    closing = [({'finger1_a': p, 'finger2_a': p}, 0.0) for p in range(0, 38_000, 400)]
    report('grasp: closing', timed(world, closing))
    squeeze = [({'finger1_a': p, 'finger2_a': p}, 0.0) for p in range(40_000, 55_000, 150)]
    report('grasp: squeezing (2 contacts)', timed(world, squeeze))
    report('grasp: lifting the bolt', timed(world, [({}, 0.03)] * 45))
    report('grasp: holding still', timed(world, [({}, 0.03)] * 30))


if __name__ == '__main__':
    main()
