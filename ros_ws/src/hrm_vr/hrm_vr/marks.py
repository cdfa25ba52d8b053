"""The machine-vision baseline the paper compares the VR with: find the module's mark points in
the end-camera image and solve the module's pose from them (PnP).

Each mark is a disc of its own saturated colour (scene.MARK_COLOURS), so detection is a colour
threshold (cv2.inRange) and the largest connected blob of each colour; its centroid (the mean of
its pixels, sub-pixel) is the mark's image. A blob touching the image border is rejected (part
of the disc is cut off, so its centroid is biased), as are blobs too small to locate and blobs
that are not elliptical (a disc partly hidden by something nearer). The four or more coplanar
marks then give the module's pose by cv2.solvePnP with SOLVEPNP_IPPE.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hrm_planner.scenario import TargetObjectSpec
from hrm_vr.camera import CameraModel
from hrm_vr.scene import MARK_COLOURS, RGB, mark_points_module

DEFAULT_TOLERANCE = 40  # per channel, 0..255: how far a pixel may be from the mark colour
MIN_AREA_PX = 12  # a blob smaller than this is no mark (noise, or too far to locate)
MAX_OUTLINE_DEVIATION_PX = 0.5  # beyond the blob's moment ellipse: not a whole disc
N_DEFAULT_MARKS = 4


class MarkPoseError(ValueError):
    """The module's pose cannot be solved from these marks."""


@dataclass(frozen=True)
class MarkDetection:
    """Where each mark was found: centroids (K, 2) [px] in mark order (NaN where not found),
    found flags (K,), blob areas (K,) [px] and a reason per mark ('' when found)."""

    centroids_px: np.ndarray
    found: np.ndarray
    areas_px: np.ndarray
    reasons: tuple[str, ...]

    @property
    def all_found(self) -> bool:
        """Every mark was located."""
        return bool(np.all(self.found))

    @property
    def reason(self) -> str:
        """Why marks are missing, one clause per missing mark ('' when all were found)."""
        return '; '.join(f'mark {k}: {r}' for k, r in enumerate(self.reasons) if r)


def detect_marks(
    rgb: np.ndarray,
    n_marks: int = N_DEFAULT_MARKS,
    palette: Sequence[RGB] = MARK_COLOURS,
    tolerance: int = DEFAULT_TOLERANCE,
    min_area_px: int = MIN_AREA_PX,
    max_outline_deviation_px: float = MAX_OUTLINE_DEVIATION_PX,
) -> MarkDetection:
    """Find marks 0..n-1 (mark k has colour palette[k]) in an RGB uint8 image."""
    image = np.asarray(rgb)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f'rgb must be a uint8 (H, W, 3) image, got {image.dtype} {image.shape}')
    if not 1 <= n_marks <= len(palette):
        raise ValueError(f'{n_marks} marks but {len(palette)} palette colours')
    height, width = image.shape[:2]
    centroids = np.full((n_marks, 2), np.nan)
    found = np.zeros(n_marks, dtype=bool)
    areas = np.zeros(n_marks)
    reasons = []
    for k in range(n_marks):
        colour = np.array(palette[k], dtype=int)
        lower = np.clip(colour - tolerance, 0, 255).astype(np.uint8)
        upper = np.clip(colour + tolerance, 0, 255).astype(np.uint8)
        mask = cv2.inRange(image, lower, upper)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not contours:
            reasons.append('not in the image (out of view or hidden)')
            continue
        # Pixel count of a blob ~ the area inside its outline's pixel centres + half the outline.
        outline = max(contours, key=lambda c: cv2.contourArea(c) + 0.5 * len(c))
        x, y, w, h = cv2.boundingRect(outline)
        blob = np.zeros((h, w), dtype=np.uint8)
        cv2.drawContours(blob, [outline], -1, 1, thickness=cv2.FILLED, offset=(-x, -y))
        blob &= mask[y : y + h, x : x + w] > 0  # holes (something nearer in the middle) stay out
        moments = cv2.moments(blob, binaryImage=True)
        area = moments['m00']
        areas[k] = area
        if area < min_area_px:
            reasons.append(f'too small ({area:.0f} px < {min_area_px} px)')
            continue
        if x == 0 or y == 0 or x + w == width or y + h == height:
            reasons.append('cut by the image border')
            continue
        centre = np.array([moments['m10'] / area + x, moments['m01'] / area + y])
        deviation_px = outline_deviation_px(outline.reshape(-1, 2) - centre, moments)
        if deviation_px > max_outline_deviation_px:
            reasons.append(
                f'partly hidden (its outline leaves an ellipse by {deviation_px:.2f} px)'
            )
            continue
        centroids[k] = centre
        found[k] = True
        reasons.append('')
    return MarkDetection(centroids, found, areas, tuple(reasons))


def outline_deviation_px(outline_px: np.ndarray, moments: dict[str, float]) -> float:
    """How far a blob's outline (pixel centres relative to its centroid, (N, 2)) reaches beyond
    the ellipse with the blob's area moments (cv2.moments of the binary blob) [px].

    A whole disc seen at any angle is an ellipse, and the outline pixels of a rasterised
    ellipse stay inside its moment ellipse (by 0.3 px at most over 2000 random ones, 2..60 px);
    a disc with a part hidden by something nearer has corners or bulges outside it (a disc of
    10 px radius with a fifth cut off by a straight edge: 1.1 px; of 35 px with a twentieth:
    1.0 px)."""
    area = moments['m00']
    if area <= 0.0:
        return math.inf
    # Each pixel adds 1/12 to the variance along each axis (a uniform unit square).
    cov = np.array(
        [
            [moments['mu20'] / area + 1.0 / 12.0, moments['mu11'] / area],
            [moments['mu11'] / area, moments['mu02'] / area + 1.0 / 12.0],
        ]
    )
    if not np.linalg.det(cov) > 0.0:
        return math.inf
    offsets = np.asarray(outline_px, dtype=float)
    # A uniform ellipse with covariance C is x^T C^-1 x <= 4: rho = 1 on its rim.
    rho = np.sqrt(np.einsum('ni,ij,nj->n', offsets, np.linalg.inv(cov), offsets) / 4.0)
    distance = np.hypot(offsets[:, 0], offsets[:, 1])
    with np.errstate(divide='ignore', invalid='ignore'):
        beyond = distance - distance / rho  # along the ray from the centre, past the rim
    return float(np.nanmax(beyond)) if np.any(np.isfinite(beyond)) else math.inf


def solve_module_pose(
    camera: CameraModel, centroids_px: np.ndarray, target_object: TargetObjectSpec
) -> np.ndarray:
    """T_cam_module (4x4) from the marks' pixels (K, 2) in mark order; rows with NaN (marks not
    found) are left out. MarkPoseError when fewer than 4 remain or PnP fails."""
    pixels = np.asarray(centroids_px, dtype=float)
    object_points = mark_points_module(target_object)
    if pixels.shape != object_points[:, :2].shape:
        raise MarkPoseError(
            f'{len(object_points)} marks need centroids of shape '
            f'{object_points[:, :2].shape}, got {pixels.shape}'
        )
    usable = np.all(np.isfinite(pixels), axis=1)
    if np.count_nonzero(usable) < 4:
        raise MarkPoseError(
            f'only {np.count_nonzero(usable)} of {len(pixels)} marks found: PnP needs at least 4'
        )
    objects, image, K = object_points[usable], pixels[usable], camera.intrinsics
    # Candidates: IPPE's two planar solutions (it can fail on an exactly face-on square) and
    # SQPnP's global optimum; each refined by Levenberg-Marquardt, the best reprojection wins.
    candidates = []
    for flags in (cv2.SOLVEPNP_IPPE, cv2.SOLVEPNP_SQPNP):
        try:
            count, rvecs, tvecs, _errors = cv2.solvePnPGeneric(
                objects, image, K, np.zeros(5), flags=flags
            )
        except cv2.error:
            continue
        candidates += list(zip(rvecs[:count], tvecs[:count], strict=True))
    best, best_error = None, math.inf
    for rvec, tvec in candidates:
        if not (np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
            continue
        rvec, tvec = cv2.solvePnPRefineLM(objects, image, K, np.zeros(5), rvec.copy(), tvec.copy())
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rvec)[0]
        T[:3, 3] = tvec.ravel()
        if T[2, 3] <= 0.0:
            continue  # behind the camera
        error = reprojection_error_px(camera, T, centroids_px, target_object)
        if error < best_error:
            best, best_error = T, error
    if best is None:
        raise MarkPoseError(
            'PnP (IPPE, SQPnP) found no pose in front of the camera for these marks'
        )
    return best


def reprojection_error_px(
    camera: CameraModel,
    T_cam_module: np.ndarray,
    centroids_px: np.ndarray,
    target_object: TargetObjectSpec,
) -> float:
    """Largest distance between the found marks and the marks of a pose projected [px]."""
    points = mark_points_module(target_object)
    points_cam = points @ T_cam_module[:3, :3].T + T_cam_module[:3, 3]
    pixels = np.asarray(centroids_px, dtype=float)
    usable = np.all(np.isfinite(pixels), axis=1)
    residual = camera.project(points_cam)[usable] - pixels[usable]
    return float(np.max(np.hypot(*residual.T))) if residual.size else float('nan')
