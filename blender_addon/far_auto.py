"""What the Crowd panel's automatic level-of-detail settings pick for a bake
(docs/addon.md, "Level of detail: what Auto picks").

*LOD distance* 0 is automatic: a crowd of more than *Auto LOD above*
characters gets the far level beyond the camera distance where the
instanced poses' error (their p99 against the runtime) spans less than one
pixel of the scene's render; a smaller crowd, a scene without a perspective
camera or an *Auto LOD above* of the maximum get none. *Far level* Auto
picks instanced poses when the bake can draw them (it knows the library
frames each character plays: not a retargeted rig) and either the crowd is
large (more than *Auto LOD above*: a decimated far character still keeps
its armature, about 2 ms of frame change each) or the LOD distance is at
least that sub-pixel distance (the instanced error cannot be seen there);
otherwise decimated meshes. An explicit distance or far level always wins.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import far_poses

#: p99 joint error [m] of the instanced poses (with far_correction's shapes) against the runtime's FK
#: (bench_bake.py shared-far, 1,000 x 60 s: docs/addon.md "What the level costs"; 0.093 without them).
INSTANCED_ERROR_P99 = 0.021

MESH, INSTANCED = 'MESH', 'INSTANCED'
#: *Auto LOD above* at this value: automatic LOD never (the Characters maximum).
AUTO_NEVER = 10000


@dataclass
class LodChoice:
    """The level of detail a bake uses and whether Auto picked it."""
    distance: float = 0.0     # [m]; 0 = no far level
    far: str = MESH           # MESH or INSTANCED
    auto_distance: bool = False
    auto_far: bool = False
    note: str = ""            # why an explicit choice could not be followed

    def describe(self) -> str:
        """The bake report's words for it."""
        if self.distance <= 0:
            text = "LOD off (auto)" if self.auto_distance else "LOD off"
            return f"{text}; {self.note}" if self.note else text
        kind = "instanced poses" if self.far == INSTANCED else "decimated meshes"
        text = (f"far beyond {self.distance:.0f} m{' (auto)' if self.auto_distance else ''}: "
                f"{kind}{' (auto)' if self.auto_far else ''}")
        return f"{text}; {self.note}" if self.note else text


def subpixel_distance(scene) -> float:
    """Camera distance [m] beyond which INSTANCED_ERROR_P99 spans under one
    pixel of the scene's render (0: no perspective camera)."""
    cam = scene.camera
    if cam is None or cam.type != 'CAMERA' or cam.data.type != 'PERSP':
        return 0.0
    r = scene.render
    x, y = r.resolution_x * r.resolution_percentage / 100.0, r.resolution_y * r.resolution_percentage / 100.0
    fit = cam.data.sensor_fit
    pixels = x if fit == 'HORIZONTAL' else y if fit == 'VERTICAL' else max(x, y)
    return far_poses.subpixel_distance(INSTANCED_ERROR_P99, cam.data.angle, int(round(pixels)))


def lod_distance(scene, settings, characters: int) -> LodChoice:
    """The LOD distance of a bake of a crowd of `characters` (the whole
    crowd, also for each character-set member)."""
    if scene.camera is None and (settings.lod_distance > 0 or characters > settings.lod_auto_above):
        return LodChoice(auto_distance=settings.lod_distance <= 0,
                         note="no scene camera to measure the distance from (set one before baking)")
    if settings.lod_distance > 0:
        return LodChoice(distance=float(settings.lod_distance))
    if characters <= settings.lod_auto_above or settings.lod_auto_above >= AUTO_NEVER:
        return LodChoice(auto_distance=True)
    return LodChoice(distance=subpixel_distance(scene), auto_distance=True)



def far_kind(scene, settings, choice: LodChoice, characters: int, can_instance: bool) -> LodChoice:
    """`choice` with its far level: the panel's, or Auto's rule (module doc).
    can_instance: the bake knows each character's library frames."""
    want = settings.lod_far
    if want == 'AUTO':
        choice.auto_far = True
        large = characters > settings.lod_auto_above and settings.lod_auto_above < AUTO_NEVER
        invisible = 0 < subpixel_distance(scene) <= choice.distance
        want = INSTANCED if can_instance and (large or invisible) else MESH
    elif want == INSTANCED and not can_instance:
        choice.note = "a retargeted rig gets decimated meshes (instanced poses need the library's bones)"
        want = MESH
    choice.far = want
    return choice
