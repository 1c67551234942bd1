"""Generate many houses and summarise them: connectivity, retries, counts of what they hold."""

from __future__ import annotations

from dataclasses import dataclass

from tqdm.auto import tqdm

from dgnav.sim.floorplan import HouseConfig, generate_house, house_summary
from dgnav.sim.navmesh import NavMesh


@dataclass(frozen=True)
class HouseSurvey:
    seeds: tuple[int, ...]
    components: tuple[int, ...]  # navigable components per house (1 = connected)
    attempts: tuple[int, ...]  # generator retries per house
    sizes_m: tuple[tuple[float, float], ...]
    counts: dict[str, dict[str, int]]

    @property
    def all_connected(self) -> bool:
        return all(c == 1 for c in self.components)

    def format(self) -> str:
        n = len(self.seeds)
        lines = [f"{n} houses, seeds {self.seeds[0]}..{self.seeds[-1]}: "
                 f"{sum(c == 1 for c in self.components)}/{n} with one navigable component, "
                 f"{sum(a > 0 for a in self.attempts)} needed a retry "
                 f"(max attempt index {max(self.attempts)})",
                 f"side lengths {min(min(s) for s in self.sizes_m):.1f}-"
                 f"{max(max(s) for s in self.sizes_m):.1f} m"]
        for bucket, counts in self.counts.items():
            items = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))
            lines.append(f"{bucket} ({len(counts)}): {items}")
        return "\n".join(lines)


def survey_houses(seeds, config: HouseConfig | None = None, progress: bool = True) -> HouseSurvey:
    specs, components = [], []
    for seed in tqdm(list(seeds), desc="houses", disable=not progress):
        spec = generate_house(seed, config)
        specs.append(spec)
        components.append(NavMesh.from_scene(spec).num_components)
    return HouseSurvey(tuple(s.seed for s in specs), tuple(components), tuple(s.attempt for s in specs),
                       tuple((s.width_m, s.depth_m) for s in specs), house_summary(specs))
