"""The first-person view: the robot's camera rendered with OpenGL (moderngl), headless.

:class:`FpvRenderer` draws a 3D world from the robot's centre, level, along its
heading, with a 90° horizontal field of view (:data:`~vsrc.app.view3d.DEFAULT_FOV`),
into an off-screen framebuffer of a standalone OpenGL 3.3 context made through EGL
(``moderngl.create_standalone_context(backend="egl")``: Mesa's llvmpipe renders in
software where there is no GPU, a GPU's driver where there is). The picture is read
back straight into a pygame surface of the display's pixel format (the fragment
shader writes the channels in the surface's byte order, and the projection flips y
so the first row read is the top one), on which the HUD is then drawn with pygame.

What the shader draws:

* the surfaces (walls, boxes, floor, ceiling; :func:`~vsrc.app.view3d.scene_mesh`),
  lit by fixed light from above and fogged with distance, with a 1 m grid on every
  surface so that motion is seen;
* with the overlay on, **the critical region on the world**: every surface point is
  tinted red by its point risk ``C(q) = clip(1 − d_o(q)/d, 0, 1)`` (``d_o`` its
  distance to the capsule, ``d`` the band's width) — the paper's Fig. 1 painted onto
  the surfaces the law sees — with an orange line where the band ends (``d_o = d``),
  a red line at ``C = 0.5`` and a dark red one where the capsule itself meets a
  surface (``d_o = 0``). The camera is inside the capsule (it contains the robot), so
  the capsule is shown where it matters: on what it is about to reach;
* the targets as spheres (the current one bright red, those to come dark red, the
  reached ones grey), and the exit's rectangle as a green frame.

moderngl is imported when a renderer is made, never at module import time; without
it the renderer raises ImportError naming the extra (``pip install 'vsrc[fpv]'``).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from vsrc.app.view3d import KIND, Camera, Region3, scene_mesh, sphere_mesh

__all__ = ["DEFAULT_SCALE", "FPV_EXTRA", "FpvError", "FpvRenderer", "gl_context",
           "require_moderngl"]  # fmt: skip

FPV_EXTRA = "the first-person view needs moderngl: pip install 'vsrc[fpv]'"
"""The message of the ImportError raised without moderngl."""

DEFAULT_SCALE = 0.5
"""The first-person view's default rendering scale (:class:`FpvRenderer`'s ``scale``):
half the width and height, a quarter of the pixels to shade. With Mesa's llvmpipe (no
GPU) on a shared 2-core machine that keeps a 1280×720 view above 60 frames/s
(docs/app.md, "Flying in 3D"); with a GPU, 1 costs nothing."""

FOG_COLOR = (0.74, 0.78, 0.83)
"""The background and fog colour (linear RGB 0–1): what lies beyond every surface."""

TARGET_COLORS = {
    "current": (0.93, 0.12, 0.14),
    "next": (0.55, 0.08, 0.10),
    "done": (0.62, 0.63, 0.65),
}
"""The targets' colours by state."""


class FpvError(RuntimeError):
    """The OpenGL context or framebuffer cannot be made (the message says why)."""


def require_moderngl() -> Any:
    """Import and return moderngl, or raise ImportError with :data:`FPV_EXTRA`."""
    try:
        import moderngl
    except ImportError as exc:
        raise ImportError(FPV_EXTRA) from exc
    return moderngl


_CONTEXT: dict[str, Any] = {}
_LOCK = threading.Lock()


def gl_context() -> Any:
    """The process's standalone OpenGL 3.3 context (EGL), made on first use and kept.

    Raises
    ------
    ImportError
        Without moderngl (:data:`FPV_EXTRA`).
    FpvError
        When no EGL context can be made (no libEGL, no driver).
    """
    moderngl = require_moderngl()
    with _LOCK:
        ctx = _CONTEXT.get("ctx")
        if ctx is None:
            try:
                ctx = moderngl.create_standalone_context(require=330, backend="egl")
            except Exception as exc:  # glcontext raises plain Exceptions
                raise FpvError(
                    "the first-person view cannot open an OpenGL 3.3 context through EGL "
                    f"({exc}); it needs libEGL (Mesa's works without a GPU)"
                ) from None
            _CONTEXT["ctx"] = ctx
        return ctx


_SURFACE_VERTEX = """
#version 330
uniform mat4 mvp;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
out vec3 v_pos;
out vec3 v_color;
flat out vec3 v_n;
void main() {
    vec3 light = normalize(vec3(0.35, 0.55, 0.76));
    v_color = in_color * (0.68 + 0.32 * abs(dot(in_normal, light)));
    v_pos = in_pos;
    v_n = abs(in_normal);
    gl_Position = mvp * vec4(in_pos, 1.0);
}
"""

# llvmpipe runs both sides of a branch, so the overlay is a separate program (RISK).
_SURFACE_FRAGMENT = """
#version 330
uniform vec3 fog_color;
uniform vec3 spine_a;
uniform vec3 spine_b;
uniform float region_r;
uniform float band_d;
in vec3 v_pos;
in vec3 v_color;
flat in vec3 v_n;
out vec4 f_color;

void main() {
    float z = 1.0 / gl_FragCoord.w;  // the distance ahead [m]
    vec3 col = v_color;
    vec2 uv = v_n.z > 0.7 ? v_pos.xy : (v_n.x > v_n.y ? v_pos.yz : v_pos.xz);
    vec2 fw = max(fwidth(uv), vec2(1e-5));
    vec2 g = abs(fract(uv - 0.5) - 0.5) / fw;
    float line = (1.0 - min(min(g.x, g.y), 1.0)) * clamp(1.5 - 3.0 * max(fw.x, fw.y), 0.0, 1.0);
    col *= 1.0 - 0.38 * line;
#ifdef RISK
    vec3 s = spine_b - spine_a;
    float L2 = dot(s, s);
    float t = L2 > 0.0 ? clamp(dot(v_pos - spine_a, s) / L2, 0.0, 1.0) : 0.0;
    float d_o = length(v_pos - (spine_a + t * s)) - region_r;
    float risk = clamp(1.0 - d_o / band_d, 0.0, 1.0);
    float w = 1.0 / (1.5 * max(fwidth(d_o), 1e-5));  // iso-lines ~1.5 px wide
    float band_edge = clamp(1.0 - abs(d_o - band_d) * w, 0.0, 1.0);
    float half_risk = clamp(1.0 - abs(d_o - 0.5 * band_d) * w, 0.0, 1.0);
    float capsule = max(clamp(1.0 - abs(d_o) * w, 0.0, 1.0), 0.6 * step(d_o, 0.0));
    col = mix(col, vec3(0.95, 0.14, 0.12), 0.6 * risk * risk);
    col = mix(col, vec3(1.0, 0.62, 0.08), 0.85 * band_edge);
    col = mix(col, vec3(0.85, 0.05, 0.05), 0.9 * half_risk);
    col = mix(col, vec3(0.45, 0.0, 0.0), capsule);
#endif
    col = mix(col, fog_color, clamp((z - 3.0) / 70.0, 0.0, 0.85));
    f_color = vec4(col, 1.0).SWIZZLE;
}
"""

_TARGET_VERTEX = """
#version 330
uniform mat4 mvp;
uniform vec4 sphere;  // centre, radius
in vec3 in_pos;
out vec3 v_normal;
out vec3 v_pos;
void main() {
    v_normal = in_pos;
    v_pos = sphere.xyz + sphere.w * in_pos;
    gl_Position = mvp * vec4(v_pos, 1.0);
}
"""

_TARGET_FRAGMENT = """
#version 330
uniform vec3 eye;
uniform vec3 color;
uniform vec3 fog_color;
in vec3 v_normal;
in vec3 v_pos;
out vec4 f_color;
void main() {
    float facing = max(dot(normalize(v_normal), normalize(eye - v_pos)), 0.0);
    vec3 col = color * (0.35 + 0.65 * facing) + vec3(0.35) * pow(facing, 24.0);
    float z = 1.0 / gl_FragCoord.w;
    col = mix(col, fog_color, clamp((z - 3.0) / 70.0, 0.0, 0.85));
    f_color = vec4(clamp(col, 0.0, 1.0), 1.0).SWIZZLE;
}
"""


def _swizzle(masks) -> str:
    """The GLSL swizzle that writes (r, g, b, a) in a 32-bit surface's byte order."""
    names = {}
    for channel, mask in zip("rgb", masks[:3], strict=True):
        if mask not in (0xFF, 0xFF00, 0xFF0000, 0xFF000000):
            raise FpvError(f"unsupported surface pixel format (masks {masks})")
        names[mask.bit_length() // 8 - 1] = channel
    return "".join(names.get(i, "a") for i in range(4))


class FpvRenderer:
    """Renders a 3D world from the robot's camera into a pygame surface.

    Parameters
    ----------
    world : World3D
    size : (int, int)
        The picture's width and height [px].
    like : pygame.Surface, optional
        A surface whose pixel format the picture takes (the display's, for the fastest
        blit); a plain 32-bit surface by default.
    fov : float
        Horizontal field of view [degrees].
    scale : float
        The rendering's resolution as a fraction of ``size``, in (0, 1]: the scene is
        rendered at ``scale × size`` and scaled up (bilinear) to ``size``; 1 renders at
        full size. Software OpenGL's cost grows with the pixels shaded, so this is
        the knob that trades sharpness for frames per second (:data:`DEFAULT_SCALE`).

    Attributes
    ----------
    surface : pygame.Surface
        The last picture rendered, ``size`` (reused every frame).
    render_size : (int, int)
        The resolution rendered [px].
    camera : Camera or None
        The camera of the last picture.

    Raises
    ------
    ImportError
        Without moderngl.
    FpvError
        Without an OpenGL context.
    """

    def __init__(self, world, size: tuple[int, int], *, like: Any = None, fov: float = 90.0,
                 scale: float = 1.0) -> None:  # fmt: skip
        from vsrc.app.inputs import require_pygame

        if not (isinstance(scale, int | float) and 0.0 < scale <= 1.0):
            raise ValueError(f"scale must be in (0, 1], got {scale!r}")
        pg = self.pg = require_pygame()
        moderngl = require_moderngl()
        self.world = world
        self.size = (int(size[0]), int(size[1]))
        self.fov = float(fov)
        self.scale = float(scale)
        self.render_size = (
            max(1, round(self.size[0] * scale)),
            max(1, round(self.size[1] * scale)),
        )
        self._image = self._surface(pg, self.render_size, like)
        self.surface = self._image
        if self.render_size != self.size:
            self.surface = self._surface(pg, self.size, like)
        ctx = self.ctx = gl_context()
        swizzle = _swizzle(self._image.get_masks())
        rgba = dict(zip("rgba", (*FOG_COLOR, 1.0), strict=True))
        self._clear = tuple(rgba[c] for c in swizzle)  # the background, in the surface's order
        surface_fs = _SURFACE_FRAGMENT.replace("SWIZZLE", swizzle)
        risk_fs = surface_fs.replace("#version 330\n", "#version 330\n#define RISK\n", 1)
        self.programs = {
            "plain": ctx.program(vertex_shader=_SURFACE_VERTEX, fragment_shader=surface_fs),
            "risk": ctx.program(vertex_shader=_SURFACE_VERTEX, fragment_shader=risk_fs),
            "target": ctx.program(vertex_shader=_TARGET_VERTEX,
                                  fragment_shader=_TARGET_FRAGMENT.replace("SWIZZLE", swizzle)),
        }  # fmt: skip
        rs = self.render_size
        self._buffers = (ctx.renderbuffer(rs), ctx.depth_renderbuffer(rs))
        self.fbo = ctx.framebuffer(
            color_attachments=[self._buffers[0]], depth_attachment=self._buffers[1]
        )
        mesh = scene_mesh(world)
        # the floor and the ceiling last: what walls hide of them is never shaded (early z)
        tris = mesh.reshape(-1, 3, mesh.shape[1])
        order = np.argsort(np.isin(tris[:, 0, 9], (KIND["floor"], KIND["ceiling"])), kind="stable")
        mesh = np.ascontiguousarray(tris[order].reshape(-1, mesh.shape[1]))
        self._vbos = (ctx.buffer(mesh.tobytes()), ctx.buffer(sphere_mesh()[:, :3].tobytes()))
        layout = "3f 3f 3f 4x"
        attrs = ("in_pos", "in_normal", "in_color")
        self.scenes = {
            name: ctx.vertex_array(self.programs[name], [(self._vbos[0], layout, *attrs)])
            for name in ("plain", "risk")
        }
        self.sphere = ctx.vertex_array(self.programs["target"], [(self._vbos[1], "3f", "in_pos")])
        self.triangles = len(mesh) // 3
        self.camera: Camera | None = None
        self._moderngl = moderngl
        for prog in self.programs.values():
            prog["fog_color"].value = FOG_COLOR

    @staticmethod
    def _surface(pg: Any, size: tuple[int, int], like: Any) -> Any:
        """A 32-bit surface without row padding (OpenGL reads straight into it)."""
        surface = pg.Surface(size, 0, like) if like is not None else pg.Surface(size, 0, 32)
        if surface.get_bitsize() != 32 or surface.get_pitch() != 4 * size[0]:
            surface = pg.Surface(size, 0, 32)
        return surface

    def camera_at(self, position, yaw: float) -> Camera:
        """The camera at the robot's centre ``position`` with heading ``yaw`` [rad]."""
        return Camera(position, yaw, self.size, fov=self.fov)

    def render(self, position, yaw: float, *, target: int = 0, region: Region3 | None = None):
        """Render the view from ``position`` [m] along ``yaw`` [rad]; the surface.

        Parameters
        ----------
        target : int
            The current target (0-based): earlier ones are drawn as reached.
        region : Region3, optional
            Paint the critical region's risk on the surfaces (the overlay).
        """
        mgl = self._moderngl
        ctx = self.ctx
        cam = self.camera = self.camera_at(position, yaw)
        gl_cam = Camera(cam.position, cam.yaw, self.render_size, fov=self.fov)
        mvp = (gl_cam.projection(flip_y=True) @ gl_cam.view()).T.astype("f4").tobytes()
        self.fbo.use()
        self.fbo.clear(*self._clear)
        ctx.enable(mgl.DEPTH_TEST | mgl.CULL_FACE)
        ctx.front_face = "cw"  # y is flipped, so counter-clockwise triangles appear clockwise
        name = "plain" if region is None else "risk"
        prog = self.programs[name]
        prog["mvp"].write(mvp)
        if region is not None:
            prog["spine_a"].value = tuple(float(v) for v in region.start)
            prog["spine_b"].value = tuple(float(v) for v in region.end)
            prog["region_r"].value = float(region.radius)
            prog["band_d"].value = float(region.field_width)
        self.scenes[name].render(mgl.TRIANGLES)
        prog = self.programs["target"]
        prog["mvp"].write(mvp)
        prog["eye"].value = tuple(float(v) for v in cam.position)
        for i, t in enumerate(self.world.targets):
            state = "done" if i < target else ("current" if i == target else "next")
            prog["sphere"].value = (*(float(v) for v in t.center), float(t.radius))
            prog["color"].value = TARGET_COLORS[state]
            self.sphere.render(mgl.TRIANGLES)
        ctx.disable(mgl.CULL_FACE | mgl.DEPTH_TEST)
        view = self._image.get_view("1")
        try:
            self.fbo.read_into(view, components=4)
        finally:
            del view
        if self._image is not self.surface:
            self.pg.transform.smoothscale(self._image, self.size, self.surface)
        return self.surface

    def release(self) -> None:
        """Free the renderer's OpenGL objects (the context is kept for the next one)."""
        for obj in (*self.scenes.values(), self.sphere, *self._vbos, self.fbo, *self._buffers,
                    *self.programs.values()):  # fmt: skip
            obj.release()
