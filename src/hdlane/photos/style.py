"""What is random about a photo: the style record of one frame (:class:`Style`), the distribution
it is drawn from (:class:`StyleSpace`, the config's ``render`` block), and the two ways a domain
draws it — per frame (:func:`sample_style`, a benchmark sampled across many drives) or once per
drive session and jittered per frame (:func:`session_frame_style`, :func:`session_lengths`: a
mapping drive). :class:`~hdlane.photos.render.SceneRenderer` paints a frame in its style."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..core.schema import from_mapping

LIGHTINGS = ("day", "overcast", "dusk", "night")


@dataclass
class Style:
    """Everything random about one photo (recorded next to it)."""

    lighting: str = "day"
    sun: float = 1.0
    ambient: float = 1.0
    sky_hue: float = 0.0
    asphalt: float = 95.0
    asphalt_tint: float = 0.0
    ground: str = "grass"
    marking_fade: float = 0.1
    n_vehicles: int = 1
    shadow_strength: float = 0.3
    n_shadows: int = 2
    roadside_density: float = 0.6
    glare: float = 0.0
    arrows: int = 0
    crossroad: bool = False
    noise: float = 3.0
    blur: float = 0.0
    exposure: float = 1.0
    seed: int = 0

    def record(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class StyleSpace:
    """The distribution styles are drawn from (one per domain; categories override parts)."""

    lighting: dict[str, float] = field(default_factory=lambda: {"day": 0.6, "overcast": 0.4})
    asphalt: tuple[float, float] = (70.0, 120.0)
    asphalt_tint: tuple[float, float] = (-6.0, 6.0)
    grounds: tuple[str, ...] = ("grass", "dirt", "concrete")
    marking_fade: tuple[float, float] = (0.0, 0.35)
    vehicles: tuple[int, int] = (0, 3)
    shadow_probability: float = 0.3
    shadow_strength: tuple[float, float] = (0.25, 0.5)
    shadows: tuple[int, int] = (1, 3)
    roadside_density: tuple[float, float] = (0.3, 0.9)
    glare_probability: float = 0.0
    arrow_probability: float = 0.0
    noise: tuple[float, float] = (1.0, 5.0)
    blur_probability: float = 0.2
    exposure: tuple[float, float] = (0.85, 1.15)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> "StyleSpace":
        space = from_mapping(cls, data, "render style")
        bad = sorted(set(space.lighting) - set(LIGHTINGS))
        if bad or not space.lighting or sum(space.lighting.values()) <= 0:
            raise InputError("render.lighting", f"weights over {', '.join(LIGHTINGS)} with a positive sum, got {space.lighting}")
        return space


def sample_style(space: StyleSpace, rng: np.random.Generator, **overrides: Any) -> Style:
    names = list(space.lighting)
    p = np.array([space.lighting[k] for k in names], dtype=float)
    lighting = names[int(rng.choice(len(names), p=p / p.sum()))]
    levels = {"day": (1.0, 1.0), "overcast": (0.75, 0.85), "dusk": (0.45, 0.55), "night": (0.0, 0.12)}
    sun, ambient = levels[lighting]
    shadows = rng.random() < space.shadow_probability and lighting in ("day", "dusk")
    style = Style(
        lighting=lighting,
        sun=float(sun * rng.uniform(0.9, 1.1)),
        ambient=float(ambient * rng.uniform(0.85, 1.15)),
        sky_hue=float(rng.uniform(-1, 1)),
        asphalt=float(rng.uniform(*space.asphalt)),
        asphalt_tint=float(rng.uniform(*space.asphalt_tint)),
        ground=str(rng.choice(list(space.grounds))),
        marking_fade=float(rng.uniform(*space.marking_fade)),
        n_vehicles=int(rng.integers(space.vehicles[0], space.vehicles[1] + 1)),
        shadow_strength=float(rng.uniform(*space.shadow_strength)) if shadows else 0.0,
        n_shadows=int(rng.integers(space.shadows[0], space.shadows[1] + 1)) if shadows else 0,
        roadside_density=float(rng.uniform(*space.roadside_density)),
        glare=float(rng.uniform(0.6, 1.0)) if rng.random() < space.glare_probability else 0.0,
        arrows=int(rng.integers(1, 3)) if rng.random() < space.arrow_probability else 0,
        crossroad=False,
        noise=float(rng.uniform(*space.noise)),
        blur=float(rng.uniform(0.5, 1.2)) if rng.random() < space.blur_probability else 0.0,
        exposure=float(rng.uniform(*space.exposure)),
        seed=int(rng.integers(0, 2 ** 31 - 1)),
    )
    for key, value in overrides.items():
        setattr(style, key, value)
    return style


def session_frame_style(session: Style, space: StyleSpace, rng: np.random.Generator, jitter: float) -> Style:
    """One frame of a drive session: the session's look (``session``, drawn once with
    :func:`sample_style`) with small per-frame changes. What a session fixes is what one drive on one
    day in one district shares: the lighting, the district's asphalt, ground and roadside density,
    the paint's age, the traffic level and the camera's settings; these move by ``jitter`` x their
    range (sd, clipped to the range). What happens frame by frame is drawn per frame: how many
    vehicles (Poisson around the session's traffic), cast shadows (the space's probability, in sun
    only), motion blur, arrows, glare, and the object-placement seed."""
    def near(value: float, bounds: tuple[float, float]) -> float:
        low, high = min(bounds), max(bounds)
        return float(np.clip(value + rng.normal(0.0, jitter * (high - low)), low, high))

    shadows = session.lighting in ("day", "dusk") and rng.random() < space.shadow_probability
    return Style(
        lighting=session.lighting,
        sun=float(session.sun * (1.0 + rng.normal(0.0, jitter * 0.2))),  # clouds passing
        ambient=float(session.ambient * (1.0 + rng.normal(0.0, jitter * 0.2))),
        sky_hue=near(session.sky_hue, (-1.0, 1.0)),
        asphalt=near(session.asphalt, space.asphalt),
        asphalt_tint=near(session.asphalt_tint, space.asphalt_tint),
        ground=session.ground,
        marking_fade=near(session.marking_fade, space.marking_fade),
        n_vehicles=int(np.clip(rng.poisson(max(session.n_vehicles, 0.25)), *space.vehicles)),
        shadow_strength=near(session.shadow_strength or float(np.mean(space.shadow_strength)), space.shadow_strength)
        if shadows else 0.0,
        n_shadows=int(rng.integers(space.shadows[0], space.shadows[1] + 1)) if shadows else 0,
        roadside_density=near(session.roadside_density, space.roadside_density),
        glare=float(rng.uniform(0.6, 1.0)) if rng.random() < space.glare_probability else 0.0,
        arrows=int(rng.integers(1, 3)) if rng.random() < space.arrow_probability else 0,
        crossroad=False,
        noise=near(session.noise, space.noise),
        blur=float(rng.uniform(0.5, 1.2)) if rng.random() < space.blur_probability else 0.0,
        exposure=near(session.exposure, space.exposure),
        seed=int(rng.integers(0, 2 ** 31 - 1)),
    )


def session_lengths(n_frames: int, n_sessions: int, rng: np.random.Generator) -> np.ndarray:
    """Frames per session along the drive: unequal stretches (Dirichlet(4) shares, as the drives of a
    campaign differ in length), each at least one frame, summing to ``n_frames``."""
    if n_sessions > n_frames:
        raise InputError("render.sessions", f"{n_sessions} sessions for a drive of {n_frames} frames")
    extra = n_frames - n_sessions
    shares = rng.dirichlet(np.full(n_sessions, 4.0))
    counts = np.floor(shares * extra).astype(int)
    for i in np.argsort(-(shares * extra - counts))[: extra - counts.sum()]:
        counts[i] += 1  # largest remainders
    return counts + 1
