"""What each part is made of: base colour, texture, and how it reflects the key light.

Reflection is Lambert with wrap lighting (light that scatters under the surface of rubber
reaches a little past the terminator) plus a Blinn–Phong highlight,

    I = albedo · (ambient + environment + diffuse · max(0, (n·L + w) / (1 + w)))
        + specular · (n·H)^shininess

(Blinn, "Models of light reflection for computer synthesized pictures", SIGGRAPH 1977), the
highlight tinted by the albedo for metals. A metal also mirrors the room around it, which is
never black: ``environment`` is that light, so a bolt's side away from the lamp stays grey.
A metal cylinder's normal varies across its axis
only, so its highlight is a streak along the axis: the anisotropic look of a turned part.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

Rgb = tuple[float, float, float]


@dataclass(frozen=True)
class Material:
    albedo: Rgb  # 0..255 per channel: the colour under full, frontal light
    texture: str  # a kind of textures.TEXTURES
    texture_strength: float  # relative modulation of the albedo by the texture
    diffuse: float
    wrap: float  # 0: Lambert; towards 1: translucent (rubber)
    specular: float  # 0..255 · this at the peak of the highlight
    shininess: float  # Blinn–Phong exponent: larger is a smaller, sharper highlight
    metallic: bool = False  # highlight in the albedo's colour, not the light's
    threads: float = 0.0  # thread depth: tilt of the normal along the axis (round parts)
    thread_pitch_px: float = 4.0
    environment: float = 0.0  # light mirrored from the surroundings (metals)


#: The materials a scenario may name (``material:`` of a finger or object).
MATERIALS: dict[str, Material] = {
    # The paper's fingers: translucent beige silicone rubber, a faint moulding pattern.
    'rubber': Material((206, 182, 150), 'rubber', 0.07, 0.85, 0.6, 40.0, 10.0),
    # A turned steel bolt: grey, a bright streak along its axis, dark and bright threads.
    'steel': Material((138, 141, 148), 'brushed', 0.05, 0.55, 0.0, 210.0, 24.0,
                      metallic=True, threads=0.35, thread_pitch_px=5.0, environment=0.3),
    # A block of wood: brown with grain, matt.
    'wood': Material((170, 124, 82), 'wood', 0.22, 0.9, 0.1, 18.0, 8.0),
    # A printed cardboard block: pale with dark ink marks.
    'printed': Material((222, 218, 205), 'printed', 0.65, 0.9, 0.1, 20.0, 12.0),
    # The scenario's own flat colour, painted (matt, a faint speckle).
    'paint': Material((128, 128, 128), 'speckle', 0.04, 0.85, 0.1, 45.0, 18.0),
    # The arm and palm: anodised aluminium.
    'aluminium': Material((118, 120, 126), 'brushed', 0.06, 0.7, 0.0, 90.0, 16.0,
                          metallic=True, environment=0.2),
}

#: What the background is made of, for the base image.
TABLE = Material((150, 112, 78), 'wood', 0.25, 0.9, 0.0, 10.0, 6.0)
BACKDROP = Material((44, 46, 50), 'speckle', 0.08, 0.9, 0.0, 0.0, 1.0)
POSTER = Material((196, 192, 182), 'printed', 0.55, 0.9, 0.0, 0.0, 1.0)


def material(name: str, color: Rgb | None = None) -> Material:
    """The material called ``name``; ``paint`` takes ``color`` as its albedo."""
    try:
        found = MATERIALS[name]
    except KeyError:
        raise ValueError(f'unknown material {name!r}; materials are '
                         f'{", ".join(MATERIALS)}') from None
    if name == 'paint' and color is not None:
        found = replace(found, albedo=tuple(float(c) for c in color))  # type: ignore[arg-type]
    return found
