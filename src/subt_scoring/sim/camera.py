"""Camera data for the sample run: rendered left images and depth, by numpy ray casting.

The MultiSense left camera of `chinook` (`run.CAMERA_FRAME`, pinhole 1024x544,
fx = fy = 600, cx = 512, cy = 272, no distortion) is rendered at the TRUE pose of the
run: for an odometry sample k, T_darpa_camera = run.true_poses(...)[k] @
run.camera_transform(), the same poses the coded reports and the truth file's
T_darpa_base come from (they are recomputed here with run.py's functions, not read
back from the truth file).

The scene (darpa frame, metres):

- a tunnel: a floor plane through the floor under the robot (run.floor_height, with its
  local slope), a ceiling 3.6 m above it and two walls parallel to the drift, with a
  little procedural texture, lit by a headlight at the camera and fading into a dim
  gradient with distance. One tunnel is fixed per time window (from the robot's pose at
  the window's centre) so its walls do not move with the robot.
- the AprilTags (family tag16h5, ids 4-7) at their surveyed centres
  (ground_truth/fiducials_sr.txt = run.FIDUCIALS_SR). TAG_SIZE = 0.2286 m is the edge of
  the BLACK SQUARE (the outer edge of the one-cell black border, 6 of the marker's cells;
  what AprilTag's corners and pose estimation refer to), as in the Tunnel Circuit rules.
  Around it a white quiet zone of QUIET_CELLS cells (0.0381 m each). The marker pattern
  is cv2.aruco's DICT_APRILTAG_16h5 (`generateImageMarker`; `drawMarker` before OpenCV
  4.7). Orientation: every tag is a vertical plane whose normal points to -x of the darpa
  frame (out of the gate, towards the robot coming in along +x; the distal tag 7 likewise
  faces the entrance), its top edge up (+z), so its image's columns run along -y and its
  rows along -z.
- the gate: two posts and a beam just behind tags 4, 6 and 5; a small stand behind tag 7.
- the configuration-B artifacts (run.GT_SR_B) as coloured boxes (a sphere for the
  survivor) of 0.3-0.6 m centred on their surveyed positions.

The depth image is the z (along the optical axis) of the first hit, float32 metres,
NaN where nothing is hit or farther than MAX_DEPTH (the stereo range). Everything is
deterministic; no OpenGL.

`render_frame(T_darpa_camera)` renders one frame (for tests and benchmarks);
`write_camera_bag(out_dir)` writes `<run>_camera.bag` (see `scripts/make_camera_bag`):
five windows (the gate while tags 5, 6, 4 are coded, the distal tag 7, and the first
cell phone, first fire extinguisher and drill reports), each from WINDOW_S before its
first to WINDOW_S after its last coded stamp, a frame every FRAME_EVERY odometry samples
(5 Hz) plus the coded stamps themselves; every stamp is a 50 Hz odometry sample of the
run (integer ns). Images are JPEG (quality 90, image_transport's `compressed` format
'bgr8; jpeg compressed bgr8') with their camera_info on every frame; depth (32FC1,
quantised to DEPTH_STEP = 1/1024 m so bz2 compresses it) with its camera_info on every
DEPTH_EVERY-th frame (1 Hz) and at every coded stamp. The bag is bz2-compressed, about
7 MB. Only the sample run (sample_sr) has camera data.

`write_encodings_bag(out_dir)` writes `<run>_camera_encodings.bag`: the first cell phone
window's depth frames (the same renders) in every encoding the coding node reads, each
on its own topics (ENCODING_STREAMS): colour as raw bgr8, JPEG and PNG; depth as raw
32FC1 (m), raw 16UC1 (mm), and compressedDepth 32FC1 and 16UC1 written as
compressed_depth_image_transport writes them (coding.image_codecs, the plugin's default
depth_max 10 m and depth_quantization 100); and three streams the node must refuse
(UNDECODABLE_STREAMS). Against the raw 32FC1 depth, the depth each encoding carries is
off by at most: 16UC1 and compressedDepth 16UC1, 0.5 mm (rounding to mm; nothing beyond
10 m in compressedDepth); compressedDepth 32FC1, 0 to z^2 / (10100 - z) farther (3.3 mm
at 5.8 m, the cell phone; nothing at or beyond 10 m). The colour encodings do not
change depth. lz4-compressed (quick to write and play), about 5 MB.
"""

import math
import os

import numpy as np

from ..bags import ros1_messages
from ..coding import image_codecs
from ..errors import SubtScoringError
from . import bagwriting
from ..core import portable
from . import run as sample_run
from ..core.portable import matmul

WIDTH, HEIGHT = sample_run.WIDTH, sample_run.HEIGHT
FX, FY, CX, CY = sample_run.FX, sample_run.FY, sample_run.CX, sample_run.CY
CAMERA_FRAME = sample_run.CAMERA_FRAME
K = np.array([[FX, 0.0, CX], [0.0, FY, CY], [0.0, 0.0, 1.0]])

IMAGE_TOPIC = '/chinook/multisense/left/image_rect_color/compressed'
IMAGE_INFO_TOPIC = '/chinook/multisense/left/image_rect_color/camera_info'
DEPTH_TOPIC = '/chinook/multisense/depth/image'
DEPTH_INFO_TOPIC = '/chinook/multisense/depth/camera_info'

#: tag16h5 black-square edge (m), Tunnel Circuit rules.
TAG_SIZE = 0.2286
TAG_FAMILY = 'tag16h5'
#: The black square is 6 cells (1 border + 4 data + 1 border); white quiet zone around it.
TAG_CELLS = 6
QUIET_CELLS = 2
#: All tags face -x (see the module docstring).
TAG_NORMAL = (-1.0, 0.0, 0.0)
TAG_UP = (0.0, 0.0, 1.0)

MAX_DEPTH = 20.0         # m; no stereo depth beyond
FOG_START, FOG_END = 14.0, 30.0   # m of optical z: surfaces fade into the gradient
CEILING_HEIGHT = 3.6     # m above the floor
MIN_HALF_WIDTH = 2.6     # m, tunnel half width

#: Coded windows: +-WINDOW_S around the report stamps, a frame every FRAME_EVERY odometry
#: samples (50 Hz / 10 = 5 Hz) plus the report stamps themselves.
WINDOW_S = 2.0
FRAME_EVERY = 10
#: Depth (and its camera_info) on every DEPTH_EVERY-th frame of a window and always at
#: a report stamp (depth is raw float32: 2.2 MB a frame before compression).
DEPTH_EVERY = 5
JPEG_QUALITY = 90
#: Depth in the bag is quantised to this step (m); at most half of it (0.5 mm) off.
DEPTH_STEP = 1.0 / 1024.0
#: Artifact reports of the sample run whose sightings get a window (indices into
#: run.REPORT_PLAN order): the first cell phone, the first fire extinguisher, the drill.
ARTIFACT_WINDOWS = (0, 1, 3)

#: label -> (shape, size (m), BGR colour 0-1)
ARTIFACT_SHAPES = {
    'survivor': ('sphere', (0.30,), (0.15, 0.45, 0.95)),
    'backpack': ('box', (0.35, 0.30, 0.50), (0.15, 0.15, 0.80)),
    'drill': ('box', (0.30, 0.30, 0.30), (0.10, 0.60, 0.95)),
    'fire_extinguisher': ('box', (0.25, 0.25, 0.60), (0.10, 0.10, 0.90)),
    'cell_phone': ('box', (0.30, 0.30, 0.30), (0.85, 0.45, 0.15)),
}


# --------------------------------------------------------------------------- scene

class TagPlate:
    """A tag16h5 marker with its quiet zone: a textured square in a vertical plane."""

    def __init__(self, tag_id, centre, normal=TAG_NORMAL, up=TAG_UP, size=TAG_SIZE,
                 quiet_cells=QUIET_CELLS):
        self.tag_id = int(tag_id)
        self.centre = np.asarray(centre, dtype=float)
        n = np.asarray(normal, dtype=float)
        self.normal = n / portable.norm(n)
        up = np.asarray(up, dtype=float)
        up = up - self.normal * portable.dot(up, self.normal)
        self.up = up / portable.norm(up)
        # A viewer looking at the tag (along -normal) with `up` up has its right along:
        self.right = np.cross(-self.normal, self.up)
        self.size = float(size)
        self.cell = self.size / TAG_CELLS
        self.cells = TAG_CELLS + 2 * quiet_cells
        self.half = 0.5 * self.cell * self.cells
        self.texture = marker_texture(self.tag_id, quiet_cells)

    def corners(self):
        """The black square's corners (darpa): top-left, top-right, bottom-right, bottom-left."""
        h = 0.5 * self.size
        c, r, u = self.centre, self.right, self.up
        return np.array([c - h * r + h * u, c + h * r + h * u, c + h * r - h * u, c - h * r - h * u])

    def bound_points(self):
        c, r, u, h = self.centre, self.right, self.up, self.half
        return np.array([c + sr * h * r + su * h * u for sr in (-1, 1) for su in (-1, 1)])

    def hit(self, o, d):
        denom = portable.dot(d, self.normal)
        with np.errstate(divide='ignore', invalid='ignore'):
            t = portable.dot(self.centre - o, self.normal) / denom
        p = o + t[:, None] * d - self.centre
        x, y = portable.dot(p, self.right), portable.dot(p, self.up)
        ok = (t > 0) & (np.abs(x) < self.half) & (np.abs(y) < self.half) & (denom < 0)
        col = np.clip(np.floor(x / self.cell + 0.5 * self.cells), 0, self.cells - 1).astype(int)
        row = np.clip(np.floor(0.5 * self.cells - y / self.cell), 0, self.cells - 1).astype(int)
        albedo = self.texture[row, col][:, None] * np.array([0.95, 0.95, 0.95])
        return np.where(ok, t, np.inf), albedo, np.abs(denom)


class Box:
    """An axis-aligned (darpa) box: centre, full size (x, y, z), BGR colour."""

    def __init__(self, centre, size, colour):
        self.centre = np.asarray(centre, dtype=float)
        self.halfsize = 0.5 * np.asarray(size, dtype=float)
        self.colour = np.asarray(colour, dtype=float)

    def bound_points(self):
        c, h = self.centre, self.halfsize
        return np.array([c + h * np.array(s) for s in
                         [(a, b, e) for a in (-1, 1) for b in (-1, 1) for e in (-1, 1)]])

    def hit(self, o, d):
        lo, hi = self.centre - self.halfsize, self.centre + self.halfsize
        with np.errstate(divide='ignore', invalid='ignore'):
            inv = 1.0 / np.where(d == 0.0, 1e-30, d)
            t1, t2 = (lo - o) * inv, (hi - o) * inv
        tnear, tfar = np.minimum(t1, t2), np.maximum(t1, t2)
        t_in, t_out = tnear.max(axis=1), tfar.min(axis=1)
        ok = (t_out >= t_in) & (t_in > 0)
        axis = tnear.argmax(axis=1)
        cos = np.abs(d[np.arange(len(d)), axis])
        albedo = np.broadcast_to(self.colour, d.shape)
        return np.where(ok, t_in, np.inf), albedo, cos


class Sphere:
    def __init__(self, centre, radius, colour):
        self.centre = np.asarray(centre, dtype=float)
        self.radius = float(radius)
        self.colour = np.asarray(colour, dtype=float)

    def bound_points(self):
        return Box(self.centre, [2 * self.radius] * 3, self.colour).bound_points()

    def hit(self, o, d):
        oc = o - self.centre
        a = portable.dot(d, d)
        b = portable.dot(d, oc)
        disc = b * b - a * (portable.dot(oc, oc) - self.radius ** 2)
        sq = np.sqrt(np.maximum(disc, 0.0))
        t = (-b - sq) / a
        ok = (disc > 0) & (t > 0)
        p = o + t[:, None] * d - self.centre
        cos = np.abs(portable.dot(p, d)) / self.radius
        albedo = np.broadcast_to(self.colour, d.shape)
        return np.where(ok, t, np.inf), albedo, cos


class Tunnel:
    """Floor, ceiling and two walls around a straight drift.

    origin: a floor point on the drift's centre-line (darpa); axis: the drift's
    horizontal direction; floor_normal: the floor's upward normal.
    """

    def __init__(self, origin, axis, floor_normal=(0.0, 0.0, 1.0), half_width=MIN_HALF_WIDTH,
                 height=CEILING_HEIGHT):
        self.origin = np.asarray(origin, dtype=float)
        a = np.asarray(axis, dtype=float)
        a = np.array([a[0], a[1], 0.0])
        self.axis = a / portable.norm(a)
        self.lateral = np.cross([0.0, 0.0, 1.0], self.axis)
        n = np.asarray(floor_normal, dtype=float)
        self.floor_normal = n / portable.norm(n)
        self.half_width = float(half_width)
        self.height = float(height)

    @classmethod
    def at_pose(cls, T_darpa_base, half_width=MIN_HALF_WIDTH):
        """The tunnel around a base pose: along its heading, on the floor under it."""
        x, y = T_darpa_base[0, 3], T_darpa_base[1, 3]
        z, dzdx, dzdy = sample_run.floor_height(x, y)
        return cls((x, y, z), T_darpa_base[:3, 0], (-dzdx, -dzdy, 1.0), half_width)

    FLOOR = np.array([0.26, 0.31, 0.36])
    CEILING = np.array([0.22, 0.24, 0.26])
    WALL = np.array([0.33, 0.37, 0.40])
    ALBEDO = np.array([FLOOR, CEILING, WALL], dtype=np.float32)

    def hit(self, o, d):
        """First hit of rays o + t d (t > 0) from inside: (t, albedo, |cos| * |d|)."""
        n, lat, ax = (v.astype(d.dtype) for v in (self.floor_normal, self.lateral, self.axis))
        dn, dl = matmul(d, n), matmul(d, lat)
        h0 = float(portable.dot(self.origin - o, self.floor_normal))   # the floor along n (< 0)
        w0 = float(portable.dot(self.origin - o, self.lateral))
        with np.errstate(divide='ignore', invalid='ignore'):
            down = dn < 0
            tv = np.where(down, h0, h0 + self.height) / dn
            tl = np.where(dl > 0, w0 + self.half_width, w0 - self.half_width) / dl
        tv[~(tv > 1e-6)] = np.inf
        tl[~(tl > 1e-6)] = np.inf
        wall = tl < tv
        t = np.where(wall, tl, tv)
        kind = np.where(wall, 2, np.where(down, 0, 1))
        cos = np.abs(np.where(wall, dl, dn))
        tt = np.where(np.isfinite(t), t, 0.0)
        s1 = float(portable.dot(o, self.axis)) + tt * matmul(d, ax)
        s2 = float(portable.dot(o, self.lateral) + o[2]) + tt * (dl + d[:, 2])
        tex = (1.0 + 0.10 * portable.sin(1.7 * s1 + 0.3) * portable.sin(2.3 * s2) +
               0.06 * portable.sin(4.1 * s1 - 2.9 * s2)).astype(d.dtype)
        albedo = self.ALBEDO[kind] * tex[:, None]
        return t, albedo, cos


def _gate():
    """The gate's posts and beam just behind tags 4, 6 (posts) and 5 (beam), and tag 7's stand."""
    grey = (0.30, 0.42, 0.45)
    f = sample_run.FIDUCIALS_SR
    x0 = max(f[4][0], f[5][0], f[6][0]) + 0.01 + 0.075
    shapes = [Box((x0, f[4][1], 1.5), (0.15, 0.55, 3.0), grey),
              Box((x0, f[6][1], 1.5), (0.15, 0.55, 3.0), grey),
              Box((x0, 0.5 * (f[4][1] + f[6][1]), f[5][2]), (0.15, 3.9, 0.5), grey)]
    x7, y7, z7 = f[7]
    shapes.append(Box((x7 + 0.01 + 0.05, y7, 0.5 * (z7 + 0.25)), (0.10, 0.5, z7 + 0.25),
                      (0.25, 0.25, 0.28)))
    return shapes


class Scene:
    """The course's tags, gate and artifacts; the tunnel is given per frame."""

    def __init__(self, tags=None, artifacts=None, extras=None):
        fid = sample_run.FIDUCIALS_SR
        self.tags = [TagPlate(i, fid[i]) for i in sorted(fid)] if tags is None else list(tags)
        if artifacts is None:
            artifacts = []
            for label, xyz in sample_run.GT_SR_B:
                shape, size, colour = ARTIFACT_SHAPES[label]
                if shape == 'sphere':
                    artifacts.append(Sphere(xyz, size[0], colour))
                else:
                    artifacts.append(Box(xyz, size, colour))
        self.artifacts = list(artifacts)
        self.extras = _gate() if extras is None else list(extras)

    def objects(self):
        """(object, supersampling) in drawing order."""
        return [(o, 1) for o in self.extras + self.artifacts] + [(t, 3) for t in self.tags]

    def tag(self, tag_id):
        for t in self.tags:
            if t.tag_id == tag_id:
                return t
        raise KeyError(tag_id)


_SCENE = None


def default_scene():
    global _SCENE
    if _SCENE is None:
        _SCENE = Scene()
    return _SCENE


def marker_texture(tag_id, quiet_cells=QUIET_CELLS):
    """(6 + 2 q)^2 cells, 1.0 white / 0.0 black: the cv2.aruco tag16h5 marker in white."""
    import cv2
    if not hasattr(cv2, 'aruco'):
        raise SubtScoringError('rendering AprilTags needs cv2.aruco: OpenCV >= 4.7, or a build '
                               'with the contrib modules such as Debian\'s and Ubuntu\'s '
                               'python3-opencv; this is OpenCV %s' % cv2.__version__)
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_16h5)
    # OpenCV 4.7 renamed drawMarker (Ubuntu 20.04's 4.2, Debian 12's 4.6) generateImageMarker
    draw = getattr(cv2.aruco, 'generateImageMarker', None) or cv2.aruco.drawMarker
    m = draw(d, int(tag_id), TAG_CELLS)
    tex = np.ones((TAG_CELLS + 2 * quiet_cells,) * 2)
    tex[quiet_cells:quiet_cells + TAG_CELLS, quiet_cells:quiet_cells + TAG_CELLS] = m / 255.0
    return tex


# --------------------------------------------------------------------------- rendering

def camera_pose(T_darpa_base):
    """T_darpa_camera (optical frame) of a base pose."""
    return matmul(np.asarray(T_darpa_base), sample_run.camera_transform())


def project(T_darpa_camera, p_darpa):
    """(u, v, z) of darpa points (N x 3) in the image (pixel centres at integers)."""
    T = sample_run.invert(np.asarray(T_darpa_camera))
    p = matmul(np.atleast_2d(p_darpa), T[:3, :3].T) + T[:3, 3]
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.stack([CX + FX * p[:, 0] / p[:, 2], CY + FY * p[:, 1] / p[:, 2], p[:, 2]], axis=1)


_RAYS = {}


def _camera_rays(ss):
    """Ray directions in the optical frame with z = 1: (H, W, ss*ss, 3)."""
    if ss not in _RAYS:
        offs = (np.arange(ss) + 0.5) / ss - 0.5
        u = np.arange(WIDTH)[None, :, None, None] + offs[None, None, None, :]
        v = np.arange(HEIGHT)[:, None, None, None] + offs[None, None, :, None]
        x = np.broadcast_to((u - CX) / FX, (HEIGHT, WIDTH, ss, ss))
        y = np.broadcast_to((v - CY) / FY, (HEIGHT, WIDTH, ss, ss))
        r = np.stack([x, y, np.ones_like(x)], axis=-1).reshape(HEIGHT, WIDTH, ss * ss, 3)
        r = r.astype(np.float32)
        _RAYS[ss] = r
    return _RAYS[ss]


def _radiance(albedo, cos, t, d_norm):
    """Headlight shading with distance falloff, blended into a dim gradient far away."""
    r = np.where(np.isfinite(t), t, 1e3) * d_norm
    cos = np.clip(cos / d_norm, 0.0, 1.0)
    light = (0.12 + 0.88 * cos) / (1.0 + (r * (1.0 / 9.0)) ** 2)
    return (albedo * light[:, None]).astype(np.float32)


def _background(d_cam):
    """The dim gradient where nothing is hit (brighter towards the image top)."""
    g = 0.05 + 0.05 * np.clip(-d_cam[:, 1], -1.0, 1.0)
    return np.stack([g * 1.1, g, g * 0.9], axis=1)


def render_frame(T_darpa_camera, scene=None, tunnel=None):
    """One frame at a camera (optical frame) pose: (BGR uint8 HxWx3, depth float32 HxW).

    `tunnel` defaults to Tunnel.at_pose of the base under the camera. Depth is the
    first hit's optical-frame z, NaN beyond MAX_DEPTH or where nothing is hit.
    """
    T = np.asarray(T_darpa_camera, dtype=float)
    scene = scene or default_scene()
    if tunnel is None:
        tunnel = Tunnel.at_pose(matmul(T, sample_run.invert(sample_run.camera_transform())))
    R, o = T[:3, :3], T[:3, 3]
    rays = _camera_rays(1).reshape(-1, 3)
    d = matmul(rays, R.T.astype(np.float32))
    t, albedo, cos = tunnel.hit(o, d)
    colour = _radiance(albedo, cos, t, _ray_norms()).reshape(HEIGHT, WIDTH, 3)
    depth = t.reshape(HEIGHT, WIDTH).copy()
    for obj, ss in scene.objects():
        _draw(obj, ss, T, colour, depth)
    fog = np.clip((depth - FOG_START) / (FOG_END - FOG_START), 0.0, 1.0)
    fog[~np.isfinite(depth)] = 1.0
    bg = _background_image()
    colour += (bg - colour) * fog[..., None]
    image = np.clip(colour * (255.0 * 1.15) + 0.5, 0, 255).astype(np.uint8)
    depth[~(depth <= MAX_DEPTH)] = np.nan
    return image, depth.astype(np.float32)


def _ray_norms():
    if 'norms' not in _RAYS:
        _RAYS['norms'] = portable.norm(_camera_rays(1).reshape(-1, 3), axis=-1)
    return _RAYS['norms']


def _background_image():
    if 'bg' not in _RAYS:
        _RAYS['bg'] = _background(_camera_rays(1).reshape(-1, 3)).reshape(
            HEIGHT, WIDTH, 3).astype(np.float32)
    return _RAYS['bg']


def _draw(obj, ss, T, colour, depth):
    """Ray-cast one object over its image bounding rectangle, in place."""
    pts = obj.bound_points()
    if np.min(portable.norm(pts - T[:3, 3], axis=-1)) > FOG_END:
        return                     # fully in the fog
    uvz = project(T, pts)
    if np.all(uvz[:, 2] <= 0.05):
        return
    if np.any(uvz[:, 2] <= 0.05):
        u0, u1, v0, v1 = 0, WIDTH, 0, HEIGHT
    else:
        u0 = max(0, int(math.floor(uvz[:, 0].min())) - 1)
        u1 = min(WIDTH, int(math.ceil(uvz[:, 0].max())) + 2)
        v0 = max(0, int(math.floor(uvz[:, 1].min())) - 1)
        v1 = min(HEIGHT, int(math.ceil(uvz[:, 1].max())) + 2)
    if u0 >= u1 or v0 >= v1:
        return
    R, o = T[:3, :3], T[:3, 3]
    h, w = v1 - v0, u1 - u0
    # the pixel's own ray decides depth; subsamples blend colour (anti-aliasing)
    centre = matmul(_camera_rays(1)[v0:v1, u0:u1].reshape(-1, 3), R.T)
    t_c, _, _ = obj.hit(o, centre)
    cur = depth[v0:v1, u0:u1].reshape(-1)
    nearer = t_c < cur
    sub = matmul(_camera_rays(ss)[v0:v1, u0:u1].reshape(-1, 3), R.T)
    t_s, alb, cos = obj.hit(o, sub)
    rad = _radiance(alb, cos, np.where(np.isfinite(t_s), t_s, 0.0), portable.norm(sub, axis=-1))
    old = colour[v0:v1, u0:u1].reshape(-1, 3)
    old_s = np.repeat(old, ss * ss, axis=0)
    cur_s = np.repeat(cur, ss * ss)
    wins = (t_s < cur_s)[:, None]
    samples = np.where(wins, rad, old_s).reshape(h * w, ss * ss, 3)
    mixed = samples[:, 0]
    for j in range(1, ss * ss):     # the mean in a fixed order
        mixed = mixed + samples[:, j]
    mixed = mixed / (ss * ss)
    if not np.any(wins):
        return
    colour[v0:v1, u0:u1] = mixed.reshape(h, w, 3)
    depth[v0:v1, u0:u1] = np.where(nearer, t_c, cur).reshape(h, w)


# --------------------------------------------------------------------------- the camera bag

def camera_info_fields():
    """CameraInfo contents: width, height, distortion model, D, K, R, P (row-major lists)."""
    return {'width': WIDTH, 'height': HEIGHT, 'distortion_model': 'plumb_bob',
            'D': [0.0] * 5, 'K': [float(v) for v in K.reshape(-1)],
            'R': [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            'P': [FX, 0.0, CX, 0.0, 0.0, FY, CY, 0.0, 0.0, 0.0, 1.0, 0.0]}


def windows(run):
    """The coded windows of a SampleRun: list of dicts with name, centre sample, report
    samples, the samples to render and those that also get depth."""
    n = run.n
    half = int(round(WINDOW_S / sample_run.DT))
    out = []

    def window(name, report_ks, centre_k):
        lo, hi = max(0, min(report_ks) - half), min(n - 1, max(report_ks) + half)
        grid = list(range(lo, hi + 1, FRAME_EVERY))
        ks = sorted(set(grid) | set(report_ks))
        depth = sorted(set(grid[::DEPTH_EVERY]) | set(report_ks))
        out.append({'name': name, 'centre': centre_k, 'reports': sorted(report_ks),
                    'frames': ks, 'depth': depth})

    gate = [e['k'] for e in run.fiducials if e['fiducial_id'] in (4, 5, 6)]
    window('gate (tags 4, 5, 6)', gate, (min(gate) + max(gate)) // 2)
    k7 = [e['k'] for e in run.fiducials if e['fiducial_id'] == 7]
    window('distal tag 7', k7, k7[0])
    for i in ARTIFACT_WINDOWS:
        e = run.reports[i]
        window('%s (gt %d)' % (e['label'], e['gt_index']), [e['k']], e['k'])
    return out


def _window_tunnel(run, win):
    """The tunnel of a window: at its centre pose, wide enough for what is coded in it."""
    T = run.poses[win['centre']]
    tunnel = Tunnel.at_pose(T)
    need = MIN_HALF_WIDTH
    for k in win['reports']:
        for e in run.fiducials + run.reports:
            if e['k'] == k:
                p = np.asarray(e['true_position']) - tunnel.origin
                need = max(need, abs(float(portable.dot(p, tunnel.lateral))) + 0.8)
    tunnel.half_width = need
    return tunnel


def render_windows(run=None, scene=None):
    """Yield (window, k, stamp_ns, BGR image, depth or None) for every frame of every window."""
    run = run or sample_run.SampleRun()
    for win in windows(run):
        tunnel = _window_tunnel(run, win)
        for k in win['frames']:
            img, depth = render_frame(camera_pose(run.poses[k]), scene, tunnel)
            yield win, k, sample_run.T0_NS + k * sample_run.DT_NS, img, \
                (depth if k in win['depth'] else None)


def quantise_depth(depth):
    """Depth rounded to DEPTH_STEP (NaN kept): what goes in the bag. Float32 multiples of
    1/1024 m leave the low mantissa bits zero, so the bag's bz2 chunks shrink ~10x."""
    return (np.round(np.asarray(depth, dtype=np.float64) / DEPTH_STEP) * DEPTH_STEP).astype(np.float32)


def camera_info(stamp_ns, width=WIDTH, height=HEIGHT):
    """sensor_msgs/CameraInfo of the left camera at `stamp_ns`."""
    f = camera_info_fields()
    return ros1_messages.camera_info(stamp_ns, CAMERA_FRAME, height, width,
                                     f['distortion_model'], f['D'], f['K'], f['R'], f['P'])


#: Colour encodings: 'raw' (sensor_msgs/Image bgr8) and image_transport `compressed`.
COLOUR_ENCODINGS = ('raw', 'jpeg', 'png')
#: Depth encodings: raw sensor_msgs/Image and image_transport `compressedDepth`.
DEPTH_ENCODINGS = ('32FC1', '16UC1', 'compressedDepth 32FC1', 'compressedDepth 16UC1')


def encode_colour(img, encoding):
    """A compressed colour frame's (format, bytes) as image_transport's `compressed`
    plugin writes them ('jpeg' quality JPEG_QUALITY, 'png'; 'bgr8; jpeg compressed bgr8')."""
    import cv2
    if encoding not in ('jpeg', 'png'):
        raise ValueError('colour encoding %r is not one of %s' % (encoding, COLOUR_ENCODINGS))
    params = [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY] if encoding == 'jpeg' else []
    ok, buf = cv2.imencode('.jpg' if encoding == 'jpeg' else '.png', img, params)
    if not ok:
        raise ValueError('cannot encode the frame as %s' % encoding)
    return 'bgr8; %s compressed bgr8' % encoding, buf.tobytes()


def colour_message(img, stamp_ns, encoding='jpeg'):
    """The BGR image as a sensor_msgs/Image ('raw', bgr8) or an image_transport
    `compressed` CompressedImage ('jpeg', 'png': `encode_colour`)."""
    if encoding == 'raw':
        height, width = img.shape[:2]
        return ros1_messages.image(stamp_ns, CAMERA_FRAME, height, width, 'bgr8', width * 3,
                                   np.ascontiguousarray(img, dtype=np.uint8).tobytes())
    return ros1_messages.compressed_image(stamp_ns, CAMERA_FRAME, *encode_colour(img, encoding))


def depth_millimetres(depth):
    """float32 metres (NaN: none) -> uint16 millimetres (0: none), rounded: within 0.5 mm."""
    z = np.asarray(depth, dtype=np.float64)
    mm = np.zeros(z.shape, np.uint16)
    ok = np.isfinite(z) & (z > 0)
    mm[ok] = np.clip(np.round(z[ok] * 1000.0), 0, 65535).astype(np.uint16)
    return mm


def depth_message(depth, stamp_ns, encoding='32FC1', cut=None):
    """Depth (float32 metres, NaN: none; quantised with quantise_depth) as a raw Image
    ('32FC1' metres, '16UC1' millimetres) or as image_transport `compressedDepth` writes
    it ('compressedDepth 32FC1' / '... 16UC1', the plugin's default parameters).
    `cut`: keep only the first `cut` bytes of a compressedDepth's data (a damaged one)."""
    kind, _, unit = encoding.rpartition(' ')
    if unit not in ('32FC1', '16UC1') or kind not in ('', 'compressedDepth'):
        raise ValueError('depth encoding %r is not one of %s' % (encoding, DEPTH_ENCODINGS))
    values = np.asarray(depth, np.float32) if unit == '32FC1' else depth_millimetres(depth)
    if kind:
        fmt, data = image_codecs.encode_compressed_depth(values, unit)
        return ros1_messages.compressed_image(stamp_ns, CAMERA_FRAME, fmt, data[:cut])
    height, width = values.shape
    return ros1_messages.image(
        stamp_ns, CAMERA_FRAME, height, width, unit, width * values.itemsize,
        np.ascontiguousarray(values, dtype=values.dtype.newbyteorder('<')).tobytes())


def write_camera_bag(out_dir, name='sample_sr', seed=1):
    """Write out_dir/<name>_camera.bag (bz2-compressed); returns (path, windows)."""
    if name != 'sample_sr':
        raise ValueError('camera data exists for the sample run sample_sr only, not %r' % name)
    run = sample_run.SampleRun(name=name, seed=seed)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, name + '_camera.bag')
    with bagwriting.writing_bag(path, compression='bz2') as bag:
        for _, k, stamp_ns, img, depth in render_windows(run):
            stamp = stamp_ns
            bag.write(IMAGE_TOPIC, colour_message(img, stamp_ns, 'jpeg'), stamp)
            bag.write(IMAGE_INFO_TOPIC, camera_info(stamp_ns), stamp)
            if depth is not None:
                bag.write(DEPTH_TOPIC, depth_message(quantise_depth(depth), stamp_ns), stamp)
                bag.write(DEPTH_INFO_TOPIC, camera_info(stamp_ns), stamp)
    return path, windows(run)


# --------------------------------------------------------------------------- every encoding

#: The encodings bag's streams: topic -> (colour or depth encoding, its camera_info topic).
#: image_transport names: <base> raw, <base>/compressed, <base>/compressedDepth.
ENCODING_STREAMS = {
    '/encodings/colour/image': ('raw', '/encodings/colour/camera_info'),
    '/encodings/colour/image/compressed': ('jpeg', '/encodings/colour/camera_info'),
    '/encodings/colour_png/image/compressed': ('png', '/encodings/colour_png/camera_info'),
    '/encodings/depth_m/image': ('32FC1', '/encodings/depth_m/camera_info'),
    '/encodings/depth_m/image/compressedDepth': ('compressedDepth 32FC1',
                                                 '/encodings/depth_m/camera_info'),
    '/encodings/depth_mm/image': ('16UC1', '/encodings/depth_mm/camera_info'),
    '/encodings/depth_mm/image/compressedDepth': ('compressedDepth 16UC1',
                                                  '/encodings/depth_mm/camera_info'),
}
#: Streams the coding node must refuse, each for one reason (its tests play them):
#: an unknown format string, a compressedDepth PNG that does not decode, depth of the
#: wrong size (half resolution; the depth camera_info says full).
UNDECODABLE_STREAMS = {
    '/encodings/bad_format/image/compressed': 'unknown format',
    '/encodings/bad_png/image/compressedDepth': 'PNG does not decode',
    '/encodings/bad_size/image': 'wrong size',
}
#: The window the encodings bag covers: the first cell phone report's.
ENCODINGS_WINDOW = 0


def encodings_window(run):
    """The window of the encodings bag (ARTIFACT_WINDOWS[ENCODINGS_WINDOW]'s)."""
    return windows(run)[2 + ENCODINGS_WINDOW]


def undecodable_message(topic, img, depth, stamp_ns):
    """The message of an UNDECODABLE_STREAMS topic at `stamp_ns`."""
    if topic.endswith('/bad_format/image/compressed'):
        return ros1_messages.compressed_image(stamp_ns, CAMERA_FRAME, 'bgr8; h264 compressed bgr8',
                                              encode_colour(img, 'jpeg')[1])
    if topic.endswith('/bad_png/image/compressedDepth'):  # the PNG cut short
        return depth_message(depth, stamp_ns, 'compressedDepth 32FC1',
                             cut=image_codecs.CONFIG_HEADER.size + 64)
    return depth_message(depth[::2, ::2], stamp_ns, '32FC1')


def write_encodings_bag(out_dir, name='sample_sr', seed=1, run=None):
    """Write out_dir/<name>_camera_encodings.bag: the first cell phone window's depth
    frames with the colour in every COLOUR_ENCODING and the depth in every
    DEPTH_ENCODING on its own topics (ENCODING_STREAMS), each with its camera_info, and
    the UNDECODABLE_STREAMS; play it with <name>.bag (and <name>_camera.bag). Returns
    (path, the window, the stamps written). `run`: the SampleRun, if made already."""
    if name != 'sample_sr':
        raise ValueError('camera data exists for the sample run sample_sr only, not %r' % name)
    run = run or sample_run.SampleRun(name=name, seed=seed)
    win = encodings_window(run)
    tunnel = _window_tunnel(run, win)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, name + '_camera_encodings.bag')
    stamps = []
    infos = sorted({info for _, info in ENCODING_STREAMS.values()})
    with bagwriting.writing_bag(path, compression='lz4') as bag:
        for k in win['depth']:
            img, depth = render_frame(camera_pose(run.poses[k]), None, tunnel)
            depth = quantise_depth(depth)
            stamp_ns = sample_run.T0_NS + k * sample_run.DT_NS
            stamp = stamp_ns
            stamps.append(stamp_ns)
            for topic, (encoding, _) in ENCODING_STREAMS.items():
                m = (colour_message(img, stamp_ns, encoding) if encoding in COLOUR_ENCODINGS
                     else depth_message(depth, stamp_ns, encoding))
                bag.write(topic, m, stamp)
            for info in infos:
                bag.write(info, camera_info(stamp_ns), stamp)
            for topic in UNDECODABLE_STREAMS:
                bag.write(topic, undecodable_message(topic, img, depth, stamp_ns), stamp)
    return path, win, stamps
