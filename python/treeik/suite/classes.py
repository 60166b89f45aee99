"""The frozen problem suite ``treeik-suite-1``: its classes, their seeded generators and instances.

Every instance is made by ``treeik generate`` (``treeik.generate.generate``) from a
class's settings and the instance's seed, TRAC-IK style: random edge lengths and
random joint angles within the limits, forward kinematics puts the leaves, and
those points become the targets (so the random pose is an exact reference), with
obstacles kept clear of that pose. A class with ``unreachable`` moves targets out
of reach afterwards: no exact pose exists, the generator's pose is an upper bound.

Changing a class, its instance count or the generator's output changes the suite's
hash (``treeik.suite.write.SUITE_HASHES``): that is a new suite version, never an
edit of this one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from treeik._core import Scenario, TreeikError

#: The suite's version name: changing an instance means a new name.
VERSION = "treeik-suite-1"

#: Instances per class in the frozen suite (seeds 1..INSTANCES).
INSTANCES = 50


class SuiteError(TreeikError):
    """An unknown suite, class or instance, or a suite that does not match its pinned hash."""


@dataclass(frozen=True)
class SuiteClass:
    """One class of instances: a generator setting; instance ``k`` (1-based) is its seed ``k``."""

    name: str
    help: str
    mode: str  # generate()'s mode: depth, leaves or chain
    size: int
    generator: dict[str, Any] = field(default_factory=dict)  # generate()'s other arguments, except seed

    @property
    def reachable(self) -> bool:
        """Whether every instance has a known exact pose (else only a best-known score)."""
        return self.generator.get("unreachable") is None

    def instance_name(self, seed: int) -> str:
        """The name of the instance made from ``seed``."""
        return f"{self.name}-{seed:03d}"

    def command(self, seed: int) -> str:
        """The ``treeik generate`` command that makes instance ``seed``."""
        from treeik.generate import command_line

        g = self.generator
        return command_line(
            self.mode,
            self.size,
            g.get("obstacles", 0),
            seed,
            g.get("limits"),
            g.get("unreachable"),
            g.get("hand"),
            g.get("bend"),
        )

    def generate(self, seed: int) -> tuple[str, dict[str, Any]]:
        """The scenario text of instance ``seed`` and its reference pose (a solution document).

        Any seed >= 0 gives a new instance of the class (the suite uses 1..INSTANCES), so
        TRAC-IK-style runs over thousands of random reachable targets need no new code.
        """
        from treeik.generate import generate

        text, doc = generate(self.mode, self.size, seed=seed, scenario_name=self.instance_name(seed), **self.generator)
        assert doc is not None  # the generator always returns its pose (exact, or from before the move)
        return text, doc

    def scenario(self, seed: int) -> tuple[Scenario, dict[str, Any]]:
        """Instance ``seed`` as a parsed scenario, with its reference pose."""
        text, doc = self.generate(seed)
        return Scenario.parse(text, name=self.instance_name(seed)), doc


def _c(name: str, help: str, mode: str, size: int, **generator: Any) -> SuiteClass:
    return SuiteClass(name, help, mode, size, generator)


#: The classes of ``treeik-suite-1``, in report order.
CLASSES: tuple[SuiteClass, ...] = (
    _c("full-d2", "full tree of depth 2 (6 edges), 10 obstacles", "depth", 2, obstacles=10),
    _c("full-d3", "full tree of depth 3 (14 edges), 20 obstacles", "depth", 3, obstacles=20),
    _c("full-d4", "full tree of depth 4 (30 edges), 30 obstacles", "depth", 4, obstacles=30),
    _c("full-d5", "full tree of depth 5 (62 edges), 40 obstacles", "depth", 5, obstacles=40),
    _c("full-d6", "full tree of depth 6 (126 edges), 60 obstacles", "depth", 6, obstacles=60),
    _c("full-d7", "full tree of depth 7 (254 edges), 70 obstacles", "depth", 7, obstacles=70),
    _c("full-d8", "full tree of depth 8 (510 edges), 80 obstacles", "depth", 8, obstacles=80),
    _c(
        "unbalanced-32",
        "random unbalanced tree, 32 leaves, joints within +-90, 40 obstacles",
        "leaves",
        32,
        obstacles=40,
        limits=90.0,
    ),
    _c(
        "unbalanced-64",
        "random unbalanced tree, 64 leaves, joints within +-90, 60 obstacles",
        "leaves",
        64,
        obstacles=60,
        limits=90.0,
    ),
    _c("limited-d4", "full tree of depth 4, joints within +-30, 20 obstacles", "depth", 4, obstacles=20, limits=30.0),
    _c("chain-12", "chain of 12 edges, 10 obstacles", "chain", 12, obstacles=10),
    _c("chain-50", "chain of 50 edges, 30 obstacles", "chain", 50, obstacles=30),
    _c("chain-100", "chain of 100 edges, 50 obstacles", "chain", 100, obstacles=50),
    _c("chain-hand", "chain of 10 edges with a hand (a full tree of depth 2), 20 obstacles", "chain", 10, obstacles=20, hand=2),
    _c(
        "stretched-d3",
        "full tree of depth 3, nearly stretched (every joint within 5 of straight), 10 obstacles",
        "depth",
        3,
        obstacles=10,
        bend=5.0,
    ),
    _c(
        "stretched-chain-20",
        "chain of 20 edges, nearly stretched (within 3 of straight), 10 obstacles",
        "chain",
        20,
        obstacles=10,
        bend=3.0,
    ),
    _c("dense-d4", "full tree of depth 4 among 400 obstacles", "depth", 4, obstacles=400),
    _c(
        "no-exact-d4",
        "full tree of depth 4, 30 obstacles, targets moved out of reach (no exact pose)",
        "depth",
        4,
        obstacles=30,
        unreachable=0.2,
    ),
    _c(
        "no-exact-leaves-16",
        "unbalanced tree of 16 leaves within +-90, 40 obstacles, no exact pose",
        "leaves",
        16,
        obstacles=40,
        limits=90.0,
        unreachable=0.2,
    ),
)

#: Suite version name -> its classes.
SUITES: dict[str, tuple[SuiteClass, ...]] = {VERSION: CLASSES}


def suite_classes(version: str = VERSION) -> tuple[SuiteClass, ...]:
    """The classes of suite ``version``; an unknown name is refused with the valid ones."""
    try:
        return SUITES[version]
    except KeyError:
        raise SuiteError(f"unknown suite {version!r}; known suites: {', '.join(SUITES)}") from None


def find_class(name: str, version: str = VERSION) -> SuiteClass:
    """The class called ``name`` in suite ``version``."""
    for c in suite_classes(version):
        if c.name == name:
            return c
    names = ", ".join(c.name for c in suite_classes(version))
    raise SuiteError(f"unknown class {name!r} in {version}; classes: {names}")


@dataclass(frozen=True)
class Instance:
    """One instance of the suite: a class and a seed."""

    cls: SuiteClass
    seed: int

    @property
    def name(self) -> str:
        """The instance's name, e.g. ``full-d3-007``."""
        return self.cls.instance_name(self.seed)


def instances(version: str = VERSION, classes: list[str] | None = None, per_class: int | None = None) -> list[Instance]:
    """The suite's instances in order (class by class, seeds 1..INSTANCES); ``classes`` keeps only those
    classes (names or unambiguous prefixes are not guessed: exact names), ``per_class`` only the first
    ``per_class`` of each."""
    chosen = suite_classes(version) if classes is None else tuple(find_class(n, version) for n in classes)
    if per_class is not None and not 1 <= per_class <= INSTANCES:
        raise SuiteError(f"--per-class must be in 1..{INSTANCES}, not {per_class}")
    count = INSTANCES if per_class is None else per_class
    return [Instance(c, s) for c in chosen for s in range(1, count + 1)]


def find_instance(name: str, version: str = VERSION) -> Instance:
    """The instance called ``name`` (``CLASS-NNN``, e.g. ``full-d3-007``) of suite ``version``; any seed >= 1
    is accepted (seeds above INSTANCES are further instances of the class, outside the frozen suite)."""
    cls_name, sep, number = name.rpartition("-")
    if not sep or not number.isdigit() or int(number) < 1:
        raise SuiteError(f"instance {name!r}: write CLASS-NNN, e.g. {CLASSES[0].instance_name(1)}")
    return Instance(find_class(cls_name, version), int(number))


def load_instance(name: str, version: str = VERSION) -> Scenario:
    """The scenario of instance ``name`` (``CLASS-NNN``) of suite ``version``, made by its generator."""
    inst = find_instance(name, version)
    return inst.cls.scenario(inst.seed)[0]
