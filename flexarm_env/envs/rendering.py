"""Headless drawing of the arm into an RGB array (numpy only), and an optional window.

The beam is drawn from its mode shapes, its transverse deflection multiplied by
``exaggeration`` (the axis is kept at its true length): at 1x a 1 mm vibration is a
fraction of a pixel.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ArmRenderer", "ChainRenderer", "Rendered"]

BACKGROUND = (255, 255, 255)
HUB = (70, 70, 70)
BEAM = (31, 119, 180)
PAYLOAD = (214, 39, 40)
TARGET = (160, 160, 160)
TRACE = (200, 220, 240)


class Rendered:
    """What an env holding a renderer in ``self._renderer`` shares: a frame returned
    (``rgb_array``) or shown (``human``), ``close``, and pickling without the window."""

    def _present(self, frame):
        if self.render_mode == "rgb_array":
            return frame
        self._renderer.show(frame, self.metadata["render_fps"])
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # a window does not travel between processes
        return state


class ArmRenderer:
    def __init__(self, length: float, width: int = 500, height: int = 500, exaggeration: float = 5.0):
        self.length = float(length)
        self.width = int(width)
        self.height = int(height)
        self.exaggeration = float(exaggeration)
        self.scale = 0.45 * min(width, height) / (1.15 * length)  # pixels per metre
        self.center = np.array([width / 2, height / 2])
        yy, xx = np.mgrid[0:height, 0:width]
        self._px = xx + 0.5
        self._py = yy + 0.5
        self.window = None
        self.clock = None

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(xy)
        return np.column_stack([self.center[0] + self.scale * xy[:, 0], self.center[1] - self.scale * xy[:, 1]])

    def _paint(self, img, mask_alpha, color):
        a = mask_alpha[..., None]
        img[:] = img * (1 - a) + np.asarray(color, dtype=float) * a

    def _segment(self, img, p0, p1, width, color):
        lo = np.floor(np.minimum(p0, p1) - width).astype(int)
        hi = np.ceil(np.maximum(p0, p1) + width).astype(int)
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], self.width), min(hi[1], self.height)
        if x0 >= x1 or y0 >= y1:
            return
        px = self._px[y0:y1, x0:x1]
        py = self._py[y0:y1, x0:x1]
        d = p1 - p0
        L2 = float(d @ d) or 1e-12
        t = np.clip(((px - p0[0]) * d[0] + (py - p0[1]) * d[1]) / L2, 0.0, 1.0)
        dist = np.hypot(px - (p0[0] + t * d[0]), py - (p0[1] + t * d[1]))
        alpha = np.clip(width / 2 + 0.5 - dist, 0.0, 1.0)
        self._paint(img[y0:y1, x0:x1], alpha, color)

    def _disc(self, img, c, radius, color):
        self._segment(img, c, c + 1e-6, 2 * radius, color)

    def frame(self, theta: float, deflection: np.ndarray, target: float, xs: np.ndarray) -> np.ndarray:
        """uint8 (H, W, 3) image: target line, beam (axis points ``xs``, deflection ``v(xs)``)."""
        img = np.empty((self.height, self.width, 3))
        img[:] = BACKGROUND
        origin = self.center
        # target line, dashed
        ct, st = np.cos(target), np.sin(target)
        reach = 1.1 * self.length
        for k in range(12):
            a, b = (2 * k) / 24 * reach, (2 * k + 1) / 24 * reach
            p = self.to_pixels(np.array([[a * ct, a * st], [b * ct, b * st]]))
            self._segment(img, p[0], p[1], 2.0, TARGET)
        # deformed beam
        c, s = np.cos(theta), np.sin(theta)
        v = self.exaggeration * np.asarray(deflection)
        world = np.column_stack([c * xs - s * v, s * xs + c * v])
        pts = self.to_pixels(world)
        for p0, p1 in zip(pts[:-1], pts[1:]):
            self._segment(img, p0, p1, 5.0, BEAM)
        self._disc(img, origin, 14.0, HUB)
        self._segment(img, origin, self.to_pixels(np.array([[0.9 * 0.12 * c, 0.9 * 0.12 * s]]))[0], 3.0, BACKGROUND)
        self._disc(img, pts[-1], 9.0, PAYLOAD)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def show(self, frame: np.ndarray, fps: float) -> None:
        """Show a frame in a window (pygame), paced at ``fps``."""
        try:
            import pygame
        except ImportError as e:
            from gymnasium.error import DependencyNotInstalled

            raise DependencyNotInstalled(
                'render_mode="human" needs pygame: pip install "flexarm[render]" (or pip install pygame)'
            ) from e
        if self.window is None:
            pygame.init()
            pygame.display.init()
            self.window = pygame.display.set_mode((self.width, self.height))
            pygame.display.set_caption("FlexArm-v0")
            self.clock = pygame.time.Clock()
        surface = pygame.surfarray.make_surface(np.transpose(frame, (1, 0, 2)))
        self.window.blit(surface, (0, 0))
        pygame.event.pump()
        pygame.display.flip()
        self.clock.tick(fps)

    def close(self) -> None:
        if self.window is not None:
            import pygame

            pygame.display.quit()
            pygame.quit()
            self.window = None


class ChainRenderer(ArmRenderer):
    """A chain of flexible links: every deformed link (deflections exaggerated), the joints, the payload
    and the target configuration's rigid links, dashed."""

    def __init__(self, reach: float, width: int = 500, height: int = 500, exaggeration: float = 5.0):
        super().__init__(reach, width, height, exaggeration)

    def chain_frame(self, links: list[np.ndarray], target_points: np.ndarray) -> np.ndarray:
        """uint8 (H, W, 3) image from each link's axis points in the plane [m], (k, 2) each, shoulder
        first, and the target configuration's joints and tip, (n_links + 1, 2)."""
        img = np.empty((self.height, self.width, 3))
        img[:] = BACKGROUND
        target = self.to_pixels(target_points)
        for a, b in zip(target[:-1], target[1:]):
            for k in range(10):
                self._segment(img, a + (b - a) * (2 * k) / 20, a + (b - a) * (2 * k + 1) / 20, 2.0, TARGET)
        for points in links:
            pts = self.to_pixels(points)
            for p0, p1 in zip(pts[:-1], pts[1:]):
                self._segment(img, p0, p1, 5.0, BEAM)
        self._disc(img, self.to_pixels(links[0][0])[0], 12.0, HUB)
        for points in links[1:]:
            self._disc(img, self.to_pixels(points[0])[0], 9.0, HUB)
        self._disc(img, self.to_pixels(links[-1][-1])[0], 7.0, PAYLOAD)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)
