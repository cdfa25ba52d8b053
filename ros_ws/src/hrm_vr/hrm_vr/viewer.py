"""The live 3-D viewer: meshcat's server on loopback only, the rig's scene drawn into it.

Pure Python (no rclpy); the node (viewer_node) only feeds it.

Why not `meshcat.Visualizer()`: meshcat 0.3.2 starts `python -m meshcat.servers.zmqserver`,
whose command line takes neither host nor port (it tries 7000, 7001, ... for the page and 6000,
... for ZMQ) and whose file server calls tornado's `Application.listen(port)` without an address,
so the page and its websocket listen on every interface (0.0.0.0 and ::) although the printed URL
says 127.0.0.1. `LiveViewer` runs meshcat's own `ZMQWebSocketBridge` (its page, its JavaScript,
its scene cache for browsers that connect later) in a subprocess whose sockets it binds itself:
the web port on 127.0.0.1 (the first free one from `port`, or any free one for port 0: the OS
picks, so two test runs never collide), ZMQ on 127.0.0.1 at a port the OS picks. The subprocess
has its own session (Ctrl-C in a terminal does not tear it down half-way) and exits when its
stdin closes, so it never outlives the process that started it, even one killed by SIGKILL.

Geometry is uploaded once per shape; a frame only moves it (meshcat `set_transform`), and the
server never sees a `set_property` per frame (it keeps every one for browsers that join later).
"""

from __future__ import annotations

import math
import os
import select
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import meshcat
import meshcat.geometry as g
import meshcat.transformations as tf
import numpy as np
import umsgpack
import zmq

from hrm_planner.conversions import z_axis_rotation
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import rotation_from_rpy
from hrm_planner.robot import RobotSpec, default_robot_spec
from hrm_planner.scenario import ObstacleSpec
from hrm_planner.task_view import TaskView
from hrm_vr.camera import CameraRig
from hrm_vr.scene import module_pose

HOST = '127.0.0.1'
"""The only address the viewer's sockets are bound to."""
DEFAULT_PORT = 7000
PORT_ATTEMPTS = 100
"""Ports tried from the requested one (meshcat's own habit: a busy 7000 gives 7001)."""
START_TIMEOUT_S = 20.0
REPLY_TIMEOUT_S = 5.0
STOP_TIMEOUT_S = 5.0

ARM_COLOR = 0x9999A6
OBSTACLE_COLOR = 0xE64D33
OBSTACLE_OPACITY = 0.6
CLOSEST_COLOR = 0xFFE600
MODULE_COLOR = 0x2F6FD0
MARK_COLOR = 0xFFFFFF
TOOL_PATH_COLOR = 0x00B050
CLOSEST_LINE_RADIUS_M = 0.006
CLOSEST_END_RADIUS_M = 0.015
MARK_THICKNESS_M = 0.002
HIDDEN_SCALE = 1e-6
"""Scale of a pooled shape not in use (hidden by its transform, not by a kept property)."""
DEFAULT_CAMERA_EYE_M = (2.9, 2.1, 2.5)
DEFAULT_CAMERA_TARGET_M = (0.0, 0.0, 1.2)

_Y_TO_Z = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""Rx(+90 deg): meshcat's (three.js) cylinders have their axis along y; ours along z."""

_SERVER_SCRIPT = r'''
import errno, os, sys
import tornado.httpserver, tornado.ioloop, tornado.netutil, zmq
from meshcat.servers import zmqserver

host, first_port, attempts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ports = [0] if first_port == 0 else range(first_port, min(first_port + attempts, 65536))
sockets = None
for port in ports:
    try:
        sockets = tornado.netutil.bind_sockets(port, address=host)
        break
    except OSError as error:
        if error.errno != errno.EADDRINUSE:
            raise
if sockets is None:
    sys.exit(f'no free port in {first_port}..{ports[-1]} on {host}')


class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
    """meshcat's bridge with its web server on the sockets bound above (its own listen()
    would bind every interface)."""

    def make_app(self):
        app = super().make_app()

        def listen(_port, **kwargs):
            server = tornado.httpserver.HTTPServer(app, **kwargs)
            server.add_sockets(sockets)
            return server

        app.listen = listen
        return app


bridge = LoopbackBridge(zmq_url=f'tcp://{host}:*', host=host,
                        port=sockets[0].getsockname()[1])
bridge.zmq_url = bridge.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
print(f'zmq_url={bridge.zmq_url}')
print(f'web_url={bridge.web_url}', flush=True)
sys.stdout = sys.stderr


def on_stdin(fd, events):
    if not os.read(fd, 4096):  # the starting process closed it, or is gone
        bridge.ioloop.stop()


bridge.ioloop.add_handler(sys.stdin.fileno(), on_stdin, tornado.ioloop.IOLoop.READ)
bridge.run()
sys.stderr.flush()
os._exit(0)
'''


class ViewerError(RuntimeError):
    """The viewer's server did not start, or stopped answering."""


Vec3 = tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class PlacedShape:
    """A solid at a pose: 'sphere' (radius_m), 'box' (size_m, full edges) or 'capsule'
    (radius_m, length_m of the axis along local z without the caps). `pose` is world_T_shape
    (4, 4)."""

    shape: str
    pose: np.ndarray
    radius_m: float | None = None
    size_m: Vec3 | None = None
    length_m: float | None = None

    @property
    def signature(self) -> tuple[Any, ...]:
        """What fixes the geometry (not the pose): equal signatures share uploaded shapes."""
        return (self.shape, self.radius_m, self.size_m, self.length_m)


def pose_matrix(rotation: np.ndarray, translation_m: np.ndarray) -> np.ndarray:
    """The 4 x 4 transform of a rotation (3, 3) and a translation (3,)."""
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = translation_m
    return pose


def obstacle_shapes(obstacles: Sequence[ObstacleSpec], t_s: float) -> list[PlacedShape]:
    """The scenario's obstacles at task time t (position + velocity * t, fixed orientation)."""
    shapes = []
    for spec in obstacles:
        center = np.array(spec.position_m, dtype=float) + np.array(spec.velocity_m_s) * t_s
        shapes.append(
            PlacedShape(
                spec.shape,
                pose_matrix(rotation_from_rpy(*spec.rpy_rad), center),
                spec.radius_m,
                spec.size_m,
                spec.length_m,
            )
        )
    return shapes


# Marker types and actions of visualization_msgs/Marker (read duck-typed: no ROS import here).
MARKER_ARROW, MARKER_CUBE, MARKER_SPHERE, MARKER_CYLINDER = 0, 1, 2, 3
MARKER_DELETE, MARKER_DELETEALL = 2, 3


def _marker_pose(marker: Any) -> np.ndarray:
    p, o = marker.pose.position, marker.pose.orientation
    pose = tf.quaternion_matrix([o.w, o.x, o.y, o.z])  # normalizes; identity for a zero one
    pose[:3, 3] = (p.x, p.y, p.z)
    return pose


def obstacles_from_markers(markers: Sequence[Any]) -> list[PlacedShape] | None:
    """The obstacles of a /hrm/planner/markers array (namespace 'obstacles': marker 3i is
    obstacle i, 3i+1 and 3i+2 the caps of a capsule); None when the array has none."""
    found = [
        m
        for m in markers
        if m.ns == 'obstacles' and m.action not in (MARKER_DELETE, MARKER_DELETEALL)
    ]
    if not found:
        return None
    shapes = []
    for marker in sorted((m for m in found if m.id % 3 == 0), key=lambda m: m.id):
        pose, scale = _marker_pose(marker), marker.scale
        if marker.type == MARKER_SPHERE:
            shapes.append(PlacedShape('sphere', pose, radius_m=0.5 * scale.x))
        elif marker.type == MARKER_CUBE:
            shapes.append(PlacedShape('box', pose, size_m=(scale.x, scale.y, scale.z)))
        elif marker.type == MARKER_CYLINDER:
            shapes.append(PlacedShape('capsule', pose, radius_m=0.5 * scale.x, length_m=scale.z))
    return shapes


def closest_pairs_from_markers(
    markers: Sequence[Any],
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """(point on obstacle, point on arm) of each arrow in namespace 'closest'; None when the
    array has no 'closest' marker at all (an empty list when it only clears them)."""
    found = [m for m in markers if m.ns == 'closest']
    if not found:
        return None
    return [
        (
            np.array([m.points[0].x, m.points[0].y, m.points[0].z]),
            np.array([m.points[1].x, m.points[1].y, m.points[1].z]),
        )
        for m in found
        if m.type == MARKER_ARROW
        and m.action not in (MARKER_DELETE, MARKER_DELETEALL)
        and len(m.points) >= 2
    ]


class _CommandLink:
    """What meshcat.Visualizer sends its commands through: a ZMQ REQ socket that gives up
    after a timeout (meshcat's own window waits forever for a server that died)."""

    def __init__(self, zmq_url: str, reply_timeout_s: float) -> None:
        self.zmq_url = zmq_url
        self._timeout_ms = round(reply_timeout_s * 1000)
        self._context = zmq.Context()
        self._socket = self._connect()

    def _connect(self) -> zmq.Socket:
        socket = self._context.socket(zmq.REQ)
        socket.setsockopt(zmq.LINGER, 0)
        socket.connect(self.zmq_url)
        return socket

    def send(self, command: Any) -> None:
        data = command.lower()
        self._socket.send_multipart(
            [data['type'].encode('utf-8'), data['path'].encode('utf-8'), umsgpack.packb(data)]
        )
        if not self._socket.poll(self._timeout_ms):
            self._socket.close()
            self._socket = self._connect()  # a REQ socket without its reply is stuck
            raise ViewerError(
                f'the meshcat server at {self.zmq_url} did not answer within {self._timeout_ms} ms'
            )
        self._socket.recv()

    def close(self) -> None:
        self._socket.close()
        self._context.term()


def _start_server(
    port: int, port_attempts: int, timeout_s: float
) -> tuple[subprocess.Popen[bytes], str, str, Any]:
    """The server subprocess, its ZMQ and web URLs, and its stderr file (read on failure)."""
    stderr = tempfile.TemporaryFile(prefix='hrm_vr_meshcat_')  # noqa: SIM115 (server's life)
    process = subprocess.Popen(
        [sys.executable, '-u', '-c', _SERVER_SCRIPT, HOST, str(port), str(port_attempts)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=stderr,
        start_new_session=True,
        env={**os.environ, 'PYTHONWARNINGS': 'ignore::DeprecationWarning'},
    )
    lines: dict[str, str] = {}
    pending = b''
    deadline = time.monotonic() + timeout_s
    assert process.stdout is not None
    fd = process.stdout.fileno()  # read unbuffered: select() does not see a buffer's lines
    while 'web_url' not in lines:
        remaining = deadline - time.monotonic()
        chunk = (
            os.read(fd, 4096)
            if remaining > 0 and select.select([fd], [], [], remaining)[0]
            else b''
        )
        if not chunk:  # timed out, or the server exited (EOF)
            _stop_process(process)
            stderr.seek(0)
            detail = stderr.read().decode('utf-8', 'replace').strip().splitlines()[-5:]
            stderr.close()
            raise ViewerError(
                f'the meshcat server did not start within {timeout_s:g} s '
                f'(exit code {process.returncode}): '
                f'{" | ".join(detail) or "no output"}'
            )
        pending += chunk
        *complete, pending = pending.split(b'\n')
        for line in complete:
            key, _, value = line.decode('utf-8', 'replace').strip().partition('=')
            lines[key] = value
    return process, lines['zmq_url'], lines['web_url'], stderr


def _stop_process(process: subprocess.Popen[bytes]) -> None:
    """Close its lifeline (stdin), wait, kill it if it lingers; reap it either way."""
    if process.stdin is not None and not process.stdin.closed:
        process.stdin.close()
    try:
        process.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=STOP_TIMEOUT_S)
    if process.stdout is not None:
        process.stdout.close()


class LiveViewer:
    """A meshcat scene served on http://127.0.0.1:PORT/static/: the arm's capsules, obstacles,
    the target module, the planned tool path and the closest points, moved on every call."""

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        port_attempts: int = PORT_ATTEMPTS,
        start_timeout_s: float = START_TIMEOUT_S,
        reply_timeout_s: float = REPLY_TIMEOUT_S,
    ) -> None:
        if not 0 <= port <= 65535:
            raise ValueError(f'port {port}: expected 0 (any free port) .. 65535')
        self.commands = 0
        """meshcat commands sent (a repeated transform is not sent)."""
        self._transforms: dict[str, np.ndarray] = {}
        self._arm_key: tuple[float, ...] | None = None
        self._arm_lengths_m = np.zeros(0)
        self._obstacle_keys: list[tuple[Any, ...]] = []
        self._module_key: tuple[Any, ...] | None = None
        self._tool_path_m: np.ndarray | None = None
        self._closest_pool = 0
        self._closest_shown = 0
        self._closed = False
        self._process, self.zmq_url, self.url, self._stderr = _start_server(
            port, port_attempts, start_timeout_s
        )
        try:
            self.port = int(self.url.rsplit(':', 1)[1].split('/', 1)[0])
            self._link = _CommandLink(self.zmq_url, reply_timeout_s)
            self._vis = meshcat.Visualizer(window=self._link)['hrm']
            self._vis.delete()
            self.set_camera(DEFAULT_CAMERA_EYE_M, DEFAULT_CAMERA_TARGET_M)
        except BaseException:
            _stop_process(self._process)
            self._stderr.close()
            raise

    # ---- process -----------------------------------------------------------------------------

    @property
    def server_pid(self) -> int:
        """The server subprocess's pid (for checks of its sockets)."""
        return self._process.pid

    @property
    def alive(self) -> bool:
        """Whether the server subprocess is still running."""
        return self._process.poll() is None

    def close(self) -> None:
        """Stop the server subprocess and wait for it: nothing is left running."""
        if self._closed:
            return
        self._closed = True
        self._link.close()
        _stop_process(self._process)
        self._stderr.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # ---- low level ---------------------------------------------------------------------------

    def _check(self) -> None:
        """Fail at once when the server is gone (a command would wait for the reply timeout)."""
        if self._closed or not self.alive:
            raise ViewerError(
                f'the meshcat server of {self.url} is {"closed" if self._closed else "gone"}'
            )

    def _object(self, path: str, geometry: Any, material: Any) -> None:
        self._check()
        self._vis[path].set_object(geometry, material)
        self.commands += 1

    def _transform(self, path: str, matrix: np.ndarray) -> None:
        """Move a node; a transform equal to the last one sent there is not sent again."""
        matrix = np.asarray(matrix, dtype=float)
        last = self._transforms.get(path)
        if last is not None and np.array_equal(last, matrix):
            return
        self._check()
        self._vis[path].set_transform(matrix)
        self._transforms[path] = matrix.copy()
        self.commands += 1

    def _delete(self, path: str) -> None:
        self._check()
        self._vis[path].delete()
        self._transforms = {
            key: value
            for key, value in self._transforms.items()
            if key != path and not key.startswith(path + '/')
        }
        self.commands += 1

    def set_camera(self, eye_m: Sequence[float], target_m: Sequence[float]) -> None:
        """Look at `target_m` from `eye_m` (world, z up); the mouse orbits about the target.

        meshcat 0.3.2's orbit controls always look at the page's origin and no command moves
        that target, so the drawing (with meshcat's grid and axes) is shifted by -target
        instead and the camera placed at eye - target."""
        target = np.asarray(target_m, dtype=float)
        offset = np.asarray(eye_m, dtype=float) - target
        shift = pose_matrix(np.eye(3), -target)
        for path in ('/meshcat', '/Grid', '/Axes'):
            self._vis[path].set_transform(shift)
        # the camera sits in meshcat's y-up 'rotated' frame: (x, z, -y) of the world offset
        self._vis['/Cameras/default/rotated/<object>'].set_property(
            'position', [float(offset[0]), float(offset[2]), float(-offset[1])]
        )
        self.commands += 4

    # ---- the arm -----------------------------------------------------------------------------

    def set_arm(self, origins_m: np.ndarray, radii_m: Sequence[float]) -> None:
        """Capsule k from origin k to origin k+1 with radius radii_m[k] (origins (n+1, 3)).

        Shapes are uploaded on the first call (or new radii); later calls move them: one
        transform per moved segment, and its length only when that changed."""
        origins = np.asarray(origins_m, dtype=float)
        radii = tuple(float(r) for r in radii_m)
        if origins.shape != (len(radii) + 1, 3):
            raise ValueError(
                f'{len(radii)} radii need ({len(radii) + 1}, 3) origins, got {origins.shape}'
            )
        if radii != self._arm_key:
            self._delete('arm')
            for k, radius in enumerate(radii):
                material = g.MeshLambertMaterial(color=ARM_COLOR)
                self._object(f'arm/{k}/rod', g.Cylinder(1.0, radius), material)
                self._object(f'arm/{k}/cap_a', g.Sphere(radius), material)
                self._object(f'arm/{k}/cap_b', g.Sphere(radius), material)
            self._arm_key = radii
            self._arm_lengths_m = np.full(len(radii), -1.0)
        for k in range(len(radii)):
            axis = origins[k + 1] - origins[k]
            length = float(np.linalg.norm(axis))
            self._transform(f'arm/{k}', pose_matrix(z_axis_rotation(axis), origins[k]))
            if abs(length - self._arm_lengths_m[k]) > 1e-9:
                self._transform(f'arm/{k}/rod', _rod_transform(length))
                self._transform(f'arm/{k}/cap_b', pose_matrix(np.eye(3), [0.0, 0.0, length]))
                self._arm_lengths_m[k] = length

    # ---- obstacles ---------------------------------------------------------------------------

    def set_obstacles(
        self, obstacles: Sequence[ObstacleSpec | PlacedShape], t_s: float = 0.0
    ) -> None:
        """The obstacles at task time t (scenario specs) or as placed shapes (markers).

        A changed set (count, shapes, sizes) is uploaded again; otherwise only moved."""
        shapes = [
            o if isinstance(o, PlacedShape) else obstacle_shapes([o], t_s)[0] for o in obstacles
        ]
        keys = [shape.signature for shape in shapes]
        if keys != self._obstacle_keys:
            self._delete('obstacles')
            material = g.MeshLambertMaterial(color=OBSTACLE_COLOR, opacity=OBSTACLE_OPACITY)
            for i, shape in enumerate(shapes):
                self._solid(f'obstacles/{i}', shape, material)
            self._obstacle_keys = keys
        for i, shape in enumerate(shapes):
            self._transform(f'obstacles/{i}', shape.pose)

    def _solid(self, path: str, shape: PlacedShape, material: Any) -> None:
        if shape.shape == 'sphere':
            self._object(f'{path}/body', g.Sphere(_size(shape.radius_m)), material)
        elif shape.shape == 'box':
            size = shape.size_m or (0.0, 0.0, 0.0)
            self._object(f'{path}/body', g.Box([_size(v) for v in size]), material)
        elif shape.shape == 'capsule':
            radius, length = _size(shape.radius_m), float(shape.length_m or 0.0)
            self._object(f'{path}/body', g.Cylinder(1.0, radius), material)
            self._transform(f'{path}/body', _rod_transform(length, -0.5 * length))
            for end, z_m in (('cap_a', -0.5 * length), ('cap_b', 0.5 * length)):
                self._object(f'{path}/{end}', g.Sphere(radius), material)
                self._transform(f'{path}/{end}', pose_matrix(np.eye(3), [0.0, 0.0, z_m]))
        else:
            raise ValueError(f'unknown shape {shape.shape!r}')

    # ---- the target module -------------------------------------------------------------------

    def set_target_module(
        self,
        face_pose: np.ndarray | None,
        size_m: Sequence[float] = (),
        mark_points_m: Sequence[Sequence[float]] = (),
        mark_radius_m: float = 0.0,
    ) -> None:
        """The module to grab: a box of `size_m` (width x, height y, depth z) whose face is
        centred at `face_pose` (world_T_face) and extends along its +z, with the mark discs on
        the face (toward the tool) at (x, y) from its centre. None removes it."""
        if face_pose is None:
            if self._module_key is not None:
                self._delete('target')
                self._module_key = None
            return
        size = tuple(float(v) for v in size_m)
        marks = tuple((float(x), float(y)) for x, y in mark_points_m)
        key = (size, marks, float(mark_radius_m))
        if key != self._module_key:
            self._delete('target')
            self._object(
                'target/box', g.Box(list(size)), g.MeshLambertMaterial(color=MODULE_COLOR)
            )
            self._transform('target/box', pose_matrix(np.eye(3), [0.0, 0.0, 0.5 * size[2]]))
            for j, (x, y) in enumerate(marks):
                self._object(
                    f'target/mark{j}',
                    g.Cylinder(MARK_THICKNESS_M, mark_radius_m),
                    g.MeshBasicMaterial(color=MARK_COLOR),
                )
                self._transform(
                    f'target/mark{j}',
                    pose_matrix(np.eye(3), [x, y, -0.5 * MARK_THICKNESS_M]) @ _Y_TO_Z,
                )
            self._module_key = key
        self._transform('target', face_pose)

    # ---- lines -------------------------------------------------------------------------------

    def set_tool_path(self, points_m: np.ndarray | Sequence[Sequence[float]]) -> None:
        """The planned tool path as a line through points (M, 3); fewer than 2 removes it."""
        points = np.asarray(points_m, dtype=float).reshape(-1, 3)
        if self._tool_path_m is not None and np.array_equal(points, self._tool_path_m):
            return
        self._tool_path_m = points
        if len(points) < 2:
            self._delete('tool_path')
            return
        self._object(
            'tool_path',
            g.Line(
                g.PointsGeometry(points.T.astype(np.float32)),
                g.LineBasicMaterial(color=TOOL_PATH_COLOR, linewidth=2.0),
            ),
            None,
        )

    def set_closest_points(self, pairs: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        """A short rod from each obstacle point to its arm point, a ball on the arm point.

        Rods come from a pool that only grows: unused ones are scaled to nothing."""
        material = g.MeshLambertMaterial(color=CLOSEST_COLOR)
        for n in range(self._closest_pool, len(pairs)):
            self._object(f'closest/{n}/rod', g.Cylinder(1.0, CLOSEST_LINE_RADIUS_M), material)
            self._object(f'closest/{n}/end', g.Sphere(CLOSEST_END_RADIUS_M), material)
        self._closest_pool = max(self._closest_pool, len(pairs))
        for n, (on_obstacle, on_arm) in enumerate(pairs):
            a, b = np.asarray(on_obstacle, dtype=float), np.asarray(on_arm, dtype=float)
            length = float(np.linalg.norm(b - a))
            self._transform(f'closest/{n}', pose_matrix(z_axis_rotation(b - a), a))
            self._transform(f'closest/{n}/rod', _rod_transform(length))
            self._transform(f'closest/{n}/end', pose_matrix(np.eye(3), [0.0, 0.0, length]))
        hidden = np.diag([HIDDEN_SCALE, HIDDEN_SCALE, HIDDEN_SCALE, 1.0])
        for n in range(len(pairs), self._closest_shown):
            self._transform(f'closest/{n}', hidden)
        self._closest_shown = len(pairs)


def _size(value: float | None) -> float:
    """A drawable size: three.js shapes of size 0 are degenerate, so at least 1e-6 m."""
    return max(float(value or 0.0), 1e-6)


def _rod_transform(length_m: float, start_m: float = 0.0) -> np.ndarray:
    """A unit-height meshcat cylinder (axis y, centred) made a rod from z = start along +z."""
    length = max(length_m, 1e-6)
    return (
        pose_matrix(np.eye(3), [0.0, 0.0, start_m + 0.5 * length])
        @ _Y_TO_Z
        @ np.diag([1.0, length, 1.0, 1.0])
    )


class LiveScene:
    """What the viewer shows, from the latest inputs; `flush()` sends what changed since.

    Inputs arrive at any rate (a fast unpaced run gives thousands of joint states a second);
    the node calls `flush()` at its update rate, so the browser sees at most that many frames.
    Obstacles and closest points come from the notebook's markers while they are fresh (the
    notebook's own view of the current instant), else from the task's scenario at the task time
    of the latest joint state (obstacles move as position + velocity * t); the arm is the
    measured state through the FK of the task's robot (the default robot before a task).
    """

    def __init__(
        self,
        viewer: LiveViewer,
        markers_fresh_s: float = 2.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.viewer = viewer
        self.markers_fresh_s = markers_fresh_s
        self._clock = clock
        self.task: TaskView | None = None
        self._robot: RobotSpec = default_robot_spec()
        self._kinematics = ArmKinematics(self._robot)
        self._q_rad: np.ndarray | None = None
        self._stamp_s = 0.0
        self._marker_obstacles: list[PlacedShape] | None = None
        self._marker_pairs: list[tuple[np.ndarray, np.ndarray]] | None = None
        self._markers_wall_s = -math.inf
        self._tool_path_m: np.ndarray | None = None
        self._dirty: set[str] = set()
        self._markers_were_fresh = False
        self.frames = 0
        """Flushes that changed the drawing."""

    @property
    def q_rad(self) -> np.ndarray | None:
        """The latest measured joint angles given (drawn at the next flush), (7,)."""
        return self._q_rad

    def set_task(self, task: TaskView) -> None:
        """A newly loaded (or started) task: its robot, obstacles and target module."""
        self.task = task
        if task.scenario.robot != self._robot:
            self._robot = task.scenario.robot
            self._kinematics = ArmKinematics(self._robot)
        self._dirty |= {'task', 'arm', 'obstacles'}

    def set_joint_state(self, q_rad: np.ndarray, stamp_s: float) -> None:
        """The latest measured joint angles and their (simulated) stamp."""
        self._q_rad = np.array(q_rad, dtype=float)
        self._stamp_s = stamp_s
        self._dirty.add('arm')
        if self.task is not None and any(
            any(o.velocity_m_s) for o in self.task.scenario.obstacles
        ):
            self._dirty.add('obstacles')

    def set_markers(self, markers: Sequence[Any]) -> None:
        """A /hrm/planner/markers array: its obstacles and closest points, if it has them."""
        obstacles = obstacles_from_markers(markers)
        pairs = closest_pairs_from_markers(markers)
        if obstacles is not None:
            self._marker_obstacles = obstacles
            self._dirty.add('obstacles')
        if pairs is not None:
            self._marker_pairs = pairs
            self._dirty.add('closest')
        if obstacles is not None or pairs is not None:
            self._markers_wall_s = self._clock()

    def set_tool_path(self, points_m: np.ndarray) -> None:
        """The planned tool path (M, 3)."""
        self._tool_path_m = np.asarray(points_m, dtype=float).reshape(-1, 3)
        self._dirty.add('tool_path')

    def flush(self) -> bool:
        """Send what changed since the last flush; whether the drawing changed."""
        fresh = self._clock() - self._markers_wall_s <= self.markers_fresh_s
        if fresh != self._markers_were_fresh:  # the markers' view started or went stale
            self._dirty |= {'obstacles', 'closest'}
            self._markers_were_fresh = fresh
        if not self._dirty:
            return False
        dirty, self._dirty = self._dirty, set()
        viewer = self.viewer
        commands = viewer.commands
        if 'task' in dirty and self.task is not None:
            scenario = self.task.scenario
            target = scenario.target_object
            viewer.set_target_module(
                module_pose(scenario, CameraRig(self._robot)),
                target.size_m,
                target.mark_points_m,
                target.mark_radius_m,
            )
        if 'arm' in dirty and self._q_rad is not None:
            self._kinematics.update(self._q_rad)
            viewer.set_arm(self._kinematics.origins_m, self._robot.segment_radius_m)
        if 'obstacles' in dirty:
            if fresh and self._marker_obstacles is not None:
                viewer.set_obstacles(self._marker_obstacles)
            elif self.task is not None:
                viewer.set_obstacles(
                    self.task.scenario.obstacles, self.task.task_time_s(self._stamp_s)
                )
        if 'closest' in dirty:
            viewer.set_closest_points((self._marker_pairs or []) if fresh else [])
        if 'tool_path' in dirty and self._tool_path_m is not None:
            viewer.set_tool_path(self._tool_path_m)
        if viewer.commands == commands:  # all as drawn already (the same markers again)
            return False
        self.frames += 1
        return True
