"""The benchmark's scenarios and evaluation budgets (full and ``--quick``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from treeik._core import Scenario
from treeik.bundled import load_bundled


@dataclass(frozen=True)
class Case:
    """One benchmark scenario: a bundled file, or a generator setting (one scenario per seed)."""

    name: str
    budget: int  # evaluations per run, the same for every solver
    bundled: str | None = None
    generator: dict[str, Any] = field(default_factory=dict)  # generate()'s arguments except seed

    @property
    def solvable(self) -> bool:
        """Whether an exact pose is known to exist."""
        if self.bundled is not None:
            return self.bundled != "unreachable"
        return self.generator.get("unreachable") is None

    def source(self, seed: int) -> str:
        """Where the scenario of run ``seed`` comes from (file or generator command)."""
        if self.bundled is not None:
            return f"scenarios/{self.bundled}.txt"
        from treeik.generate import command_line

        g = self.generator
        return command_line(g["mode"], g["size"], g.get("obstacles", 0), seed, g.get("limits"), g.get("unreachable"))

    def scenario(self, seed: int) -> tuple[Scenario, float | None]:
        """The scenario of run ``seed`` and the squared score of its known reference pose (if any)."""
        if self.bundled is not None:
            return load_bundled(self.bundled), (0.0 if self.solvable else None)
        from treeik.generate import generate

        g = dict(self.generator)
        mode, size = g.pop("mode"), g.pop("size")
        text, doc = generate(mode, size, seed=seed, scenario_name=self.name, **g)
        sc = Scenario.parse(text, name=self.name)
        if doc is None:
            return sc, None
        from treeik.solution import parse_solution

        return sc, float(sc.evaluate(parse_solution(doc, sc), objective="squared").score)


def _budget(edges: int) -> int:
    return 10_000 if edges <= 30 else 20_000


def _gen(name: str, mode: str, size: int, edges: int, **kw: Any) -> Case:
    return Case(name, _budget(edges), generator={"mode": mode, "size": size, **kw})


#: The bundled scenarios in the benchmark (all of them).
BUNDLED = (
    "report-example",
    "narrow-passage",
    "joint-limits",
    "chain-and-unbalanced",
    "deep-tree",
    "unreachable",
)


def full_suite() -> list[Case]:
    """The full benchmark: every bundled scenario and generated ones of depth 2 to 6, obstacles
    10 to 200, chains, unbalanced trees, joint limits and unreachable targets."""
    cases = []
    for name in BUNDLED:
        edges = load_bundled(name).dof
        cases.append(Case(name, _budget(edges), bundled=name))
    cases += [
        _gen("gen-depth2-obst10", "depth", 2, 6, obstacles=10),
        _gen("gen-depth3-obst10", "depth", 3, 14, obstacles=10),
        _gen("gen-depth3-obst50", "depth", 3, 14, obstacles=50),
        _gen("gen-depth3-obst200", "depth", 3, 14, obstacles=200),
        _gen("gen-depth3-limits60-obst20", "depth", 3, 14, obstacles=20, limits=60.0),
        _gen("gen-depth4-obst30", "depth", 4, 30, obstacles=30),
        _gen("gen-depth5-obst60", "depth", 5, 62, obstacles=60),
        _gen("gen-depth6-obst60", "depth", 6, 126, obstacles=60),
        _gen("gen-chain5-obst10", "chain", 5, 5, obstacles=10),
        _gen("gen-chain20-limits90-obst40", "chain", 20, 20, obstacles=40, limits=90.0),
        _gen("gen-leaves8-obst30", "leaves", 8, 20, obstacles=30),
        _gen("gen-leaves16-limits90-obst60", "leaves", 16, 40, obstacles=60, limits=90.0),
        _gen("gen-depth3-obst20-unreachable0.2", "depth", 3, 14, obstacles=20, unreachable=0.2),
        _gen("gen-leaves8-obst30-unreachable0.3", "leaves", 8, 20, obstacles=30, unreachable=0.3),
        _gen("gen-chain8-obst20-unreachable0.2", "chain", 8, 8, obstacles=20, unreachable=0.2),
    ]
    return cases


def quick_suite() -> list[Case]:
    """A few small cases with small budgets, for tests and a smoke run."""
    return [
        Case("report-example", 1_500, bundled="report-example"),
        Case("unreachable", 1_500, bundled="unreachable"),
        Case("gen-chain3-obst5", 1_500, generator={"mode": "chain", "size": 3, "obstacles": 5}),
        Case(
            "gen-depth2-obst5-unreachable0.3",
            1_500,
            generator={"mode": "depth", "size": 2, "obstacles": 5, "unreachable": 0.3},
        ),
    ]
