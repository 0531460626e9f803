"""The smallest step and motion the monitor reads (its segments' kinds, the step's part, target
and stage), shared by the tests that judge a step without planning one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FakeSegment:
    kind: str


@dataclass
class FakeMotion:
    segments: tuple


@dataclass
class FakeStep:
    part: str
    target: np.ndarray
    stage: str = "build"
