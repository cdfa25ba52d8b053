"""Tests of hrm_vr.viewer and hrm_vr.viewer_node: the page in a real headless browser.

The scene is drawn by meshcat's JavaScript in headless Chromium (software WebGL) and compared
by screenshot with the same page without the arm: the arm must change many pixels, nearly all
of them where its capsules project with meshcat's camera, while two loads of the empty scene
are the same picture. The server must listen on 127.0.0.1 only, serve its page and script
itself (no internet), and leave no process behind, nor must the browser.
"""

from __future__ import annotations

import io
import math
import os
import shutil
import socket
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator

import numpy as np
import psutil
import pytest
import rclpy
from nav_msgs.msg import Path as PathMsg
from PIL import Image
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from hrm_msgs_py.conversions import topic_qos
from hrm_msgs_py.topics import (
    JOINT_STATES_TOPIC,
    PLANNER_MARKERS_TOPIC,
    PLANNER_TASK_TOPIC,
    PLANNER_TOOL_PATH_TOPIC,
)
from hrm_planner.conversions import (
    JOINT_NAMES,
    closest_point_markers,
    marker_array,
    obstacle_markers,
    tool_path_msg,
)
from hrm_planner.distance_index import ClosestPair, DistanceReport
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.robot import default_robot_spec
from hrm_planner.scenario import parse_scenario
from hrm_planner.task_view import TaskView
from hrm_vr.viewer import (
    DEFAULT_CAMERA_EYE_M,
    DEFAULT_CAMERA_TARGET_M,
    HOST,
    LiveViewer,
    closest_pairs_from_markers,
    obstacles_from_markers,
)
from hrm_vr.viewer_node import VrViewerNode

CHROMEDRIVER = '/usr/bin/chromedriver'
CHROMIUM = shutil.which('chromium') or shutil.which('chromium-browser')
NO_BROWSER = (
    None
    if CHROMIUM and os.access(CHROMEDRIVER, os.X_OK)
    else f'the headless-browser tests need chromium and chromium-driver ({CHROMEDRIVER}): '
    'apt-get install chromium chromium-driver'
)

Q_PAPER_DEG = [0.0, -180.0, -136.93, -74.31, 24.57, 0.0, 90.0]
SCENARIO = {
    'name': 'viewer_test',
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': Q_PAPER_DEG,
    'q_target_deg': [0.0, -180.0, -139.92, 40.68, 20.57, 0.0, 90.0],
    'obstacles': [
        {'shape': 'sphere', 'radius_m': 0.08, 'position_m': [0.35, -1.8, 2.15]},
        {
            'shape': 'box',
            'size_m': [0.3, 0.2, 0.1],
            'position_m': [1.0, 1.0, 0.5],
            'velocity_m_s': [0.0, 0.0, 0.01],
        },
    ],
}
SHOT_ENV = 'HRM_VIEWER_SHOT'
"""Where to save the node test's screenshot (a .png path), when set."""
FOV_Y_DEG = 75.0  # meshcat 0.3.2's default PerspectiveCamera
PIXEL_DIFF = 40  # a pixel differs when a channel moved by more than this (of 255)
MIN_ARM_PIXELS = 1500  # of about 800 x 450: the arm covers several thousand
MAX_SAME_PIXELS = 50  # two loads of one empty scene
ARM_BAND_PX = 6.0  # slack around a capsule's projected outline
MIN_IN_ARM_BAND = 0.95  # share of the differing pixels inside the arm's projection
MIN_ARM_COVERED = 0.8  # share of the arm's projection (1 px in) whose pixels changed


# ---- processes --------------------------------------------------------------------------------


def _children() -> dict[int, str]:
    """Live (not zombie) descendants of this process: pid -> command line."""
    found = {}
    for child in psutil.Process().children(recursive=True):
        try:
            if child.status() != psutil.STATUS_ZOMBIE:
                found[child.pid] = ' '.join(child.cmdline())[:200]
        except psutil.NoSuchProcess:
            pass
    return found


@pytest.fixture(scope='module', autouse=True)
def no_leftovers() -> Iterator[None]:
    """After the module, every process it started (servers, driver, browser) is gone."""
    before = set(_children())
    yield
    deadline = time.monotonic() + 10.0
    left = {pid: line for pid, line in _children().items() if pid not in before}
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = {pid: line for pid, line in _children().items() if pid not in before}
    assert not left, f'processes left behind: {left}'


@pytest.fixture(scope='module')
def browser(no_leftovers: None) -> Iterator[object]:
    """Headless Chromium driven by chromedriver; quit (browser and driver gone) at the end."""
    if NO_BROWSER:
        if os.environ.get('CI'):  # `make test` installs them: in CI a skip would hide a fail
            pytest.fail(NO_BROWSER)
        pytest.skip(NO_BROWSER)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in (
        '--headless=new',
        '--no-sandbox',
        '--disable-gpu',
        '--window-size=800,600',
        # WebGL without a GPU is SwiftShader; Chromium wants the opt-in spelt out
        '--enable-unsafe-swiftshader',
        '--use-angle=swiftshader',
    ):
        options.add_argument(argument)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_script_timeout(10.0)
    started = [psutil.Process(driver.service.process.pid)]
    started += started[0].children(recursive=True)
    try:
        yield driver
    finally:
        driver.quit()
        _, alive = psutil.wait_procs(started, timeout=10.0)
        for process in alive:
            process.kill()
        assert not alive, f'browser processes left after quit: {alive}'


@pytest.fixture
def viewer() -> Iterator[LiveViewer]:
    """A LiveViewer on any free port; its server must be gone after close()."""
    live = LiveViewer(port=0)
    pid = live.server_pid
    try:
        yield live
    finally:
        live.close()
        assert not psutil.pid_exists(pid), 'the meshcat server outlived close()'


# ---- the page ---------------------------------------------------------------------------------


def _wait(predicate: Callable[[], object], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what}')
        time.sleep(0.05)


def _open(driver, url: str) -> None:
    """Load the page and wait for its websocket to the server."""
    driver.get(url)
    _wait(
        lambda: driver.execute_script(
            'return typeof viewer !== "undefined" && viewer.connection !== undefined '
            '&& viewer.connection.readyState === 1'
        ),
        15.0,
        'the page to connect',
    )


def _screenshot(driver) -> np.ndarray:
    """The page once its messages have stopped coming and two frames were drawn, (h, w, 3)."""
    count, quiet_since = -1, time.monotonic()
    give_up = quiet_since + 5.0
    while time.monotonic() - quiet_since < 0.3 and time.monotonic() < give_up:
        now = driver.execute_script('return viewer.num_messages_received')
        if now != count:
            count, quiet_since = now, time.monotonic()
        time.sleep(0.05)
    from selenium.common.exceptions import TimeoutException

    try:
        driver.execute_async_script(
            'const done = arguments[0];'
            'requestAnimationFrame(() => requestAnimationFrame(() => done(true)));'
        )
    except TimeoutException:
        log = [e['message'][:300] for e in driver.get_log('browser')]
        raise AssertionError(f'the page drew no frame; its console: {log}') from None
    return np.array(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert('RGB'))


def _differing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mask of the pixels where some channel differs by more than PIXEL_DIFF."""
    assert a.shape == b.shape
    return np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > PIXEL_DIFF


def _project(points_m: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (n, 2) and depths (n,) of world points in meshcat's default camera
    as LiveViewer places it (eye looking at the target, z up, 75 deg vertical field)."""
    eye, target = np.array(DEFAULT_CAMERA_EYE_M), np.array(DEFAULT_CAMERA_TARGET_M)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(points_m, dtype=float) - eye
    x, y, z = d @ right, d @ up, d @ forward
    focal_px = 0.5 * height / math.tan(math.radians(FOV_Y_DEG) / 2)
    return np.column_stack([0.5 * width + focal_px * x / z, 0.5 * height - focal_px * y / z]), z


def _arm_band(
    origins_m: np.ndarray,
    radii_m: tuple[float, ...],
    shape: tuple[int, int],
    slack_px: float = ARM_BAND_PX,
) -> np.ndarray:
    """Mask of the pixels within a projected capsule's radius (+ slack) of its axis."""
    height, width = shape
    pixels, depth = _project(origins_m, width, height)
    focal_px = 0.5 * height / math.tan(math.radians(FOV_Y_DEG) / 2)
    rows, cols = np.mgrid[0:height, 0:width]
    grid = np.column_stack([cols.ravel(), rows.ravel()]).astype(float)
    band = np.zeros(grid.shape[0], dtype=bool)
    for k, radius in enumerate(radii_m):
        a, b = pixels[k], pixels[k + 1]
        ab = b - a
        t = np.clip((grid - a) @ ab / max(float(ab @ ab), 1e-9), 0.0, 1.0)
        distance = np.linalg.norm(grid - (a + t[:, None] * ab), axis=1)
        radius_px = focal_px * radius / min(depth[k], depth[k + 1])
        band |= distance <= radius_px + slack_px
    return band.reshape(height, width)


def _browser_node(driver, path: list[str]) -> dict | None:
    """A node of our drawing as the page holds it: its world position (meshcat's z-up world,
    undoing LiveViewer's camera shift), child count and vertex count; None when missing."""
    found = driver.execute_script(
        'let node = viewer.scene_tree.children["meshcat"].children["hrm"];'
        'for (const name of arguments[0]) {'
        '  node = node && node.children[name];'
        '}'
        'if (!node) return null;'
        'node.object.updateMatrixWorld(true);'
        'const e = node.object.matrixWorld.elements;'
        'const drawn = node.children["<object>"] && node.children["<object>"].object;'
        'const position = drawn && drawn.geometry && drawn.geometry.attributes.position;'
        'return {xyz: [e[12], e[13], e[14]], vertices: position ? position.count : 0,'
        '        children: Object.keys(node.children).length};',
        path,
    )
    if found is None:
        return None
    x, y, z = found['xyz']  # three.js world is y up: meshcat (x, y, z) is three (x, z, -y)
    found['position_m'] = np.array([x, -z, y]) + DEFAULT_CAMERA_TARGET_M
    return found


def _tool_path(q_from_rad: np.ndarray, q_to_rad: np.ndarray, points: int = 50) -> np.ndarray:
    """Tool points (points, 3) along the straight joint-space motion."""
    kinematics = ArmKinematics(default_robot_spec())
    return np.array(
        [
            kinematics.tool_position_at(q_from_rad + s * (q_to_rad - q_from_rad))
            for s in np.linspace(0.0, 1.0, points)
        ]
    )


def _arm_origins(q_deg: list[float]) -> tuple[np.ndarray, tuple[float, ...]]:
    robot = default_robot_spec()
    kinematics = ArmKinematics(robot)
    kinematics.update(np.radians(q_deg))
    return kinematics.origins_m.copy(), robot.segment_radius_m


# ---- tests ------------------------------------------------------------------------------------


def test_server_listens_on_loopback_only_and_serves_the_page_itself(viewer: LiveViewer):
    """Every listening socket of the server is 127.0.0.1 (meshcat's own server binds 0.0.0.0
    and ::); a non-loopback address of this machine refuses the port; the page and meshcat's
    script come from the server (nothing from the internet)."""
    assert viewer.url == f'http://{HOST}:{viewer.port}/static/'
    listening = [
        c.laddr
        for c in psutil.Process(viewer.server_pid).net_connections('all')
        if c.status == psutil.CONN_LISTEN
    ]
    assert {addr.ip for addr in listening} == {HOST}, listening
    assert viewer.port in {addr.port for addr in listening}
    others = [
        a.address
        for addrs in psutil.net_if_addrs().values()
        for a in addrs
        if a.family == socket.AF_INET and not a.address.startswith('127.')
    ]
    for address in others:
        with pytest.raises(OSError), socket.create_connection((address, viewer.port), 1.0):
            pass
    with urllib.request.urlopen(viewer.url, timeout=5.0) as reply:
        page = reply.read().decode('utf-8')
    assert 'src="main.min.js"' in page and 'http' not in page.replace('http-equiv', '')
    with urllib.request.urlopen(viewer.url + 'main.min.js', timeout=5.0) as reply:
        assert len(reply.read()) > 500_000  # meshcat's bundled three.js viewer


def test_a_taken_port_moves_to_the_next_free_one(viewer: LiveViewer):
    """port=N takes the first free port from N, as meshcat does; each on 127.0.0.1."""
    with LiveViewer(port=viewer.port) as second:
        assert second.port > viewer.port
        assert second.url == f'http://{HOST}:{second.port}/static/'


def test_the_arm_is_drawn_where_it_projects(browser, viewer: LiveViewer):
    """Empty scene twice (the same picture), then the arm: thousands of pixels change, almost
    all inside the projection of its capsules; then the arm moved: the picture changes again."""
    _open(browser, viewer.url)
    empty = _screenshot(browser)
    _open(browser, viewer.url)
    empty_again = _screenshot(browser)
    same = int(_differing(empty, empty_again).sum())
    origins_m, radii_m = _arm_origins(Q_PAPER_DEG)
    viewer.set_arm(origins_m, radii_m)
    commands = viewer.commands
    viewer.set_arm(origins_m, radii_m)
    assert viewer.commands == commands  # the same pose again: nothing to send
    arm = _screenshot(browser)
    changed = _differing(empty, arm)
    band = _arm_band(origins_m, radii_m, changed.shape)
    inside = float((changed & band).sum()) / max(int(changed.sum()), 1)
    print(
        f'viewer: {arm.shape[1]} x {arm.shape[0]} px, empty vs empty {same} px differ, '
        f"empty vs arm {int(changed.sum())} px ({inside:.1%} inside the arm's projection, "
        f'which covers {int(band.sum())} px)'
    )
    assert same <= MAX_SAME_PIXELS
    assert changed.sum() >= MIN_ARM_PIXELS
    assert inside >= MIN_IN_ARM_BAND
    core = _arm_band(origins_m, radii_m, changed.shape, slack_px=-1.0)
    assert (changed & core).sum() >= MIN_ARM_COVERED * core.sum()
    moved_m, _ = _arm_origins([0.0, -180.0, -100.0, 30.0, 20.0, 0.0, 90.0])
    commands = viewer.commands
    viewer.set_arm(moved_m, radii_m)
    assert viewer.commands - commands <= len(radii_m)  # a frame only moves the segments
    assert _differing(arm, _screenshot(browser)).sum() >= MIN_ARM_PIXELS // 2


def test_markers_give_obstacles_and_closest_points():
    """The notebook's marker arrays read back as the obstacles (capsules from their cylinder,
    caps skipped) and the closest-point pairs; arrays without them give None."""
    scenario = parse_scenario(
        {
            **SCENARIO,
            'obstacles': [
                *SCENARIO['obstacles'],
                {
                    'shape': 'capsule',
                    'radius_m': 0.05,
                    'length_m': 0.4,
                    'position_m': [0.5, 0.0, 1.0],
                    'rpy_deg': [30.0, 0.0, 45.0],
                },
            ],
        }
    )
    obstacles = [Obstacle(spec) for spec in scenario.obstacles]
    stamp = rclpy.time.Time().to_msg()
    shapes = obstacles_from_markers(obstacle_markers(obstacles, 10.0, stamp))
    assert [s.shape for s in shapes] == ['sphere', 'box', 'capsule']
    for shape, obstacle in zip(shapes, obstacles, strict=True):
        np.testing.assert_allclose(shape.pose[:3, 3], obstacle.position_at(10.0), atol=1e-9)
        np.testing.assert_allclose(shape.pose[:3, :3], obstacle.rotation, atol=1e-9)
    assert shapes[2].radius_m == 0.05 and shapes[2].length_m == 0.4
    assert obstacles_from_markers(closest_point_markers(None, stamp)) is None
    assert closest_pairs_from_markers(closest_point_markers(None, stamp)) == []
    assert closest_pairs_from_markers(obstacle_markers(obstacles, 0.0, stamp)) is None
    pair = ClosestPair(
        3, 0, 0.5, np.array([1.0, 2.0, 3.5]), np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 1.0])
    )
    report = DistanceReport((pair,), 0.5, False, 1, 1)
    pairs = closest_pairs_from_markers(closest_point_markers(report, stamp))
    assert len(pairs) == 1
    np.testing.assert_allclose(pairs[0][1], [1.0, 2.0, 3.5])


def test_node_draws_the_measured_arm_and_the_task_at_most_at_its_rate(browser, capsys):
    """The real node (use_sim_time, and no /clock) in an in-process executor: it prints its
    URL; its page stays empty until a task and joint states arrive; a burst of 1500 joint
    states is drawn in at most update_rate_hz frames per wall second, the last state included,
    with the task's obstacles and target module, the tool path and the markers' closest points;
    the server goes with the node."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    stop = threading.Event()

    def spin() -> None:  # stops between waits, so shutdown never pulls a wait set away
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    nodes: list[Node] = []
    try:
        node = VrViewerNode(
            context=context,
            parameter_overrides=[  # no /clock: wall pacing
                Parameter('port', value=0),
                Parameter('update_rate_hz', value=20.0),
                Parameter('use_sim_time', value=True),
            ],
        )
        nodes.append(node)
        server_pid = node.viewer.server_pid
        assert f'vr_viewer: open {node.url}\n' in capsys.readouterr().out
        feeder = Node('viewer_test_feeder', context=context)
        nodes.append(feeder)
        task_pub = feeder.create_publisher(
            String, PLANNER_TASK_TOPIC, topic_qos(PLANNER_TASK_TOPIC)
        )
        joints_pub = feeder.create_publisher(
            JointState, JOINT_STATES_TOPIC, topic_qos(JOINT_STATES_TOPIC)
        )
        path_pub = feeder.create_publisher(
            PathMsg, PLANNER_TOOL_PATH_TOPIC, topic_qos(PLANNER_TOOL_PATH_TOPIC)
        )
        markers_pub = feeder.create_publisher(
            MarkerArray, PLANNER_MARKERS_TOPIC, topic_qos(PLANNER_MARKERS_TOPIC)
        )
        for each in nodes:
            executor.add_node(each)
        spinner.start()
        _open(browser, node.url)
        empty = _screenshot(browser)
        assert node.scene.frames == 0
        scenario = parse_scenario(SCENARIO)
        task_pub.publish(String(data=TaskView(3, scenario, 0.0).to_json()))
        stamp = feeder.get_clock().now().to_msg()
        path_m = _tool_path(scenario.q_initial_rad, scenario.q_target_rad)
        path_pub.publish(tool_path_msg(path_m, stamp))
        sphere = Obstacle(scenario.obstacles[0])
        up_y = np.array([0.0, 1.0, 0.0])  # segment point 0.3 m, obstacle point 0.08 m along +y
        pair = ClosestPair(
            6, 0, 0.22, sphere.position_m + 0.3 * up_y, sphere.position_m + 0.08 * up_y, up_y
        )
        markers = marker_array(
            [
                *obstacle_markers([Obstacle(spec) for spec in scenario.obstacles], 0.0, stamp),
                *closest_point_markers(DistanceReport((pair,), 0.3, False, 1, 1), stamp),
            ]
        )
        feeder.create_timer(0.2, lambda: markers_pub.publish(markers))  # as the notebook does
        _wait(lambda: node.scene.task is not None, 10.0, 'the task')
        _wait(lambda: joints_pub.get_subscription_count() > 0, 10.0, 'the joint states match')
        frames = node.scene.frames
        started = time.monotonic()
        burst = 1500
        for i in range(burst):
            q_deg = np.array(Q_PAPER_DEG)
            q_deg[2] += 30.0 * i / burst  # joint 3 sweeps 30 deg
            msg = JointState(
                name=list(JOINT_NAMES), position=[float(v) for v in np.radians(q_deg)]
            )
            msg.header.stamp.sec, milliseconds = divmod(i, 1000)
            msg.header.stamp.nanosec = milliseconds * 1_000_000
            joints_pub.publish(msg)
        last_q = np.radians(q_deg)
        _wait(
            lambda: node.scene.q_rad is not None and np.allclose(node.scene.q_rad, last_q),
            10.0,
            'the last joint state',
        )
        time.sleep(0.2)  # the next update draws it
        elapsed_s = time.monotonic() - started
        sent = node.scene.frames - frames
        shot = _screenshot(browser)
        if os.environ.get(SHOT_ENV):
            Image.fromarray(shot).save(os.environ[SHOT_ENV])
        changed = _differing(empty, shot)
        origins_m, radii_m = _arm_origins(list(np.degrees(last_q)))
        band = _arm_band(origins_m, radii_m, changed.shape)
        core = _arm_band(origins_m, radii_m, changed.shape, slack_px=-1.0)
        covered = float((changed & core).sum()) / core.sum()
        print(
            f'node: {burst} joint states in {elapsed_s:.2f} s drawn in {sent} frames; '
            f'empty vs scene {int(changed.sum())} px differ, {int(changed[~band].sum())} '
            f"outside the arm, {covered:.1%} of the arm's projection changed"
        )
        assert 1 <= sent <= math.ceil(elapsed_s * 20.0) + 2
        assert changed.sum() >= MIN_ARM_PIXELS
        assert covered >= MIN_ARM_COVERED  # the arm is where the last joint state puts it
        assert changed[~band].sum() >= 200  # the obstacles and the target module
        # what the page holds, read back from its scene (too thin to count pixels)
        line = _browser_node(browser, ['tool_path'])
        assert line is not None and line['vertices'] == len(path_m)
        for name, expected_m in (
            ('0', pair.point_on_obstacle_m),
            ('0/end', pair.point_on_segment_m),
        ):
            drawn = _browser_node(browser, ['closest', *name.split('/')])
            assert drawn is not None
            np.testing.assert_allclose(drawn['position_m'], expected_m, atol=1e-6)
        module = _browser_node(browser, ['target'])
        assert module is not None and module['children'] == 1 + 4  # the box, 4 mark discs
    finally:
        stop.set()
        if spinner.is_alive():
            spinner.join(timeout=10.0)
        executor.shutdown(timeout_sec=5.0)
        for each in nodes:
            each.destroy_node()
        rclpy.try_shutdown(context=context)
    assert not psutil.pid_exists(server_pid), 'the meshcat server outlived the node'
