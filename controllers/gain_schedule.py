r"""A gain scheduled on angles: solved lazily at the nodes of a periodic grid, multilinear between them.

:class:`~controllers.chain.ChainComposite`'s fast gain :math:`K(\theta)` depends on the d joint angles
beyond the shoulder (d = n_joints - 1), through the compliance :math:`P(\theta) = M_L(\theta)^{-1}` of
the arm at rest shape, which is :math:`2\pi`-periodic in each of them. :class:`GainSchedule` holds
:math:`K` on the grid :math:`\theta = h\,i`, :math:`h = 2\pi/N` (:data:`NODES_PER_TURN` N = 128:
h = 0.049 rad), each node solved the first time a cell around it is used, and interpolates
multilinearly inside a cell: with :math:`u_k = \theta_k / h`, :math:`i_k = \lfloor u_k\rfloor`,
:math:`t_k = u_k - i_k`,

.. math::

    K(\theta) \approx \sum_{c \in \{0, 1\}^d} \Big(\prod_k t_k^{c_k}(1 - t_k)^{1 - c_k}\Big)\, K(h\,(i + c)),

the nodes taken modulo N (a corner of weight zero, an angle on a grid line, is not needed).

Why this scheme. The schedule it replaces rounded each angle to 0.01 rad and solved a gain per cell:
its error is first order, :math:`|\delta K| \le 0.005 \sum_k |\partial_k K|`, and every 0.01 rad of
motion cost a Riccati solve in scipy (the three-link move touched 84 cells in its first 300 steps,
about 2 ms each). Multilinear interpolation is exact for the part of K linear in each angle, so its
error is second order,

.. math::

    |K(\theta) - \tilde K(\theta)| \le \frac{h^2}{8} \sum_k \max_{\text{cell}} |\partial_k^2 K|

(per entry: the bound of linear interpolation, :math:`t(1-t)h^2/2 \le h^2/8` times the second
derivative, in each coordinate in turn). On the chains' fast subsystems, scanned at random angles
(relative to the largest entry :math:`\|K\|` there), :math:`\max|\partial_k K| = 2.9` (two links) and
1.5, 2.9 (three links), :math:`\max|\partial_k^2 K| = 2.9` and 3.1, 8.1: the rounding's first-order
error is up to 1.5 % (two links) and 2.2 % (three links) of :math:`\|K\|`, this scheme's bound 0.09 %
and 0.34 % (:math:`h^2/8 = 3.0 \cdot 10^{-4}`). Measured against the gain solved at the exact angles at
150 random angles: at most 0.088 % and 0.21 % (median 0.025 %, 0.014 %), where the rounding was off by
up to 1.3 % and 1.4 % (median 0.15 %, 0.11 %); the tests assert :data:`INTERPOLATION_BOUND`. And it
takes fewer solves: a cell spans 5^d of the former ones and each node serves the 2^d cells around it
(the three-link move's first 300 steps need 38 nodes against 84 cells; the two-link move's, 14 against
64), each solved by the compiled regulator (:func:`~controllers.lqr.sampled_lqr_kernel`, 0.1 to 0.3 ms,
where scipy takes 1 to 2 ms). The interpolated gain is continuous in the angles (the rounded one
jumped between cells), and a convex combination of stabilizing gains of nearby nodes, which stays
stabilizing at this spacing (the fast loop's spectral radius over a control period at the three-link
target is 0.996915 with it and with the gain solved there; the tests check it is below 1).

The nodes live in an open-addressing hash table (:attr:`GainSchedule.table`, :attr:`GainSchedule.gains`)
that compiled code reads with :func:`interpolated_gain`: a node's key is :math:`\sum_k (i_k \bmod N) N^k`,
its place ``key & (places - 1)`` then the next free one, with twice as many places as rows of gains (so
never more than half full); Python adds the nodes (:meth:`GainSchedule.add`) and doubles the table when
its rows are used up.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from flexarm_env.jit import cached_njit

__all__ = ["GainSchedule", "NODES_PER_TURN", "INTERPOLATION_BOUND", "interpolated_gain", "table_slot", "empty_table"]

#: Grid nodes per turn of each scheduled angle: the spacing is 2 pi / 128 = 0.049 rad.
NODES_PER_TURN = 128
#: What the tests assert of the interpolated gain against the gain solved at the angles: the largest
#: entry's error at most this fraction of the largest entry (the bound of the module docstring is 0.9e-3
#: on two links, 3.4e-3 on three; measured at most 0.9e-3 and 2.1e-3).
INTERPOLATION_BOUND = 4e-3


class GainSchedule:
    """Gains of shape ``shape`` on ``n_angles`` periodic angles, ``solve(angles) -> gain`` at the nodes.

    Parameters
    ----------
    solve : callable
        The gain at a node's angles [rad] ((n_angles,) array), an array of ``shape``.
    n_angles : int
        The number d of scheduled angles (0: one constant gain).
    shape : tuple of int
        The gain's shape.
    nodes_per_turn : int, optional
        N, the grid's nodes per 2 pi (default :data:`NODES_PER_TURN`).

    Attributes
    ----------
    table : (1 + 4 capacity,) int64 array
        How many nodes are solved, then the hash table's keys (2 capacity places, -1 where free) and
        slots (each key's row in :attr:`gains`), which compiled code reads (:func:`table_slot`).
    gains : (capacity, *shape) ndarray
        The solved nodes' gains, in the order they were solved.
    """

    def __init__(self, solve, n_angles: int, shape, nodes_per_turn: int = NODES_PER_TURN):
        self.solve = solve
        self.n_angles = int(n_angles)
        self.shape = tuple(shape)
        self.nodes_per_turn = int(nodes_per_turn)
        self.step = 2.0 * math.pi / self.nodes_per_turn
        self.table = empty_table(32)
        self.gains = np.zeros((32, *self.shape))

    def __len__(self) -> int:
        """The number of solved nodes."""
        return int(self.table[0])

    @property
    def keys(self) -> np.ndarray:
        """The hash table's keys (a view of :attr:`table`; -1: a free place)."""
        return self.table[1:1 + (len(self.table) - 1) // 2]

    @property
    def slots(self) -> np.ndarray:
        """Each key's row in :attr:`gains` (a view of :attr:`table`)."""
        return self.table[1 + (len(self.table) - 1) // 2:]

    def key(self, node) -> int:
        """The key of the node of (unwrapped) grid indices ``node``: sum_k (i_k mod N) N^k."""
        N = self.nodes_per_turn
        return sum((int(i) % N) * N ** k for k, i in enumerate(node))

    def node_angles(self, node) -> np.ndarray:
        """The angles [rad] of a node, each wrapped into [0, 2 pi)."""
        return np.array([(int(i) % self.nodes_per_turn) * self.step for i in node], dtype=float)

    def slot(self, key: int) -> int:
        """The row of :attr:`gains` of the node ``key``, -1 if it is not solved (:func:`table_slot`)."""
        keys, slots = self.keys, self.slots
        mask = len(keys) - 1
        at = key & mask
        while keys[at] != -1:
            if keys[at] == key:
                return int(slots[at])
            at = (at + 1) & mask
        return -1

    def add(self, node) -> int:
        """The node's row in :attr:`gains`, solving it if it is not in the table yet."""
        key = self.key(node)
        slot = self.slot(key)
        if slot < 0:
            value = self.solve(self.node_angles(node))
            if len(self) == len(self.gains):
                self.grow()
            slot = len(self)
            self.gains[slot] = np.asarray(value, dtype=float).reshape(self.shape)
            self.place(key, slot)
            self.table[0] += 1
        return slot

    def place(self, key: int, slot: int) -> None:
        """Put ``key -> slot`` in the hash table (its place, else the next free one)."""
        keys, slots = self.keys, self.slots
        mask = len(keys) - 1
        at = key & mask
        while keys[at] != -1:
            at = (at + 1) & mask
        keys[at] = key
        slots[at] = slot

    def grow(self) -> None:
        """Twice the capacity (the hash table at most half full: its places are twice the gains' rows)."""
        keep = np.flatnonzero(self.keys != -1)
        pairs = list(zip(self.keys[keep].tolist(), self.slots[keep].tolist(), strict=True))
        count = len(self)
        self.gains = np.concatenate([self.gains, np.zeros_like(self.gains)])
        self.table = empty_table(len(self.gains))
        self.table[0] = count
        for key, slot in pairs:
            self.place(key, slot)

    def corners(self, angles):
        """((node, weight) of each corner of the cell of ``angles`` with a nonzero weight, in the order
        :func:`interpolated_gain` sums them."""
        u = np.asarray(angles, dtype=float).reshape(self.n_angles) / self.step
        lower = np.floor(u)
        t = u - lower
        out = []
        for corner in itertools.product((0, 1), repeat=self.n_angles):
            weight = 1.0
            for k, c in enumerate(corner):
                weight *= t[k] if c else 1.0 - t[k]
            if weight != 0.0:
                out.append((tuple(int(lower[k]) + c for k, c in enumerate(corner)), weight))
        return out

    def add_missing(self, missing, count: int) -> None:
        """Add the ``count`` nodes (rows of ``missing``, grid indices) that :func:`interpolated_gain` reported."""
        for node in missing[:count]:
            self.add(node)

    def gain(self, angles) -> np.ndarray:
        """The interpolated gain at ``angles`` [rad] (module docstring), solving the nodes it needs."""
        if not np.all(np.isfinite(angles)):
            raise ValueError(f"the scheduled angles must be finite, got {angles!r}")
        K = np.zeros(self.shape)
        for node, weight in self.corners(angles):
            slot = self.add(node)  # may grow the table: index it after
            K += weight * self.gains[slot]
        return K


def empty_table(capacity: int) -> np.ndarray:
    """:attr:`GainSchedule.table` for ``capacity`` nodes (a power of 2), none solved."""
    table = np.full(1 + 4 * capacity, -1, dtype=np.int64)
    table[0] = 0
    return table


@cached_njit(no_cpython_wrapper=True)
def table_slot(table, key) -> int:
    """The row of :attr:`GainSchedule.gains` of the node ``key`` (:attr:`GainSchedule.table`), -1 if it is not there."""
    places = (table.shape[0] - 1) // 2
    at = key & (places - 1)
    while table[1 + at] != -1:
        if table[1 + at] == key:
            return table[1 + places + at]
        at = (at + 1) & (places - 1)
    return -1


@cached_njit(no_cpython_wrapper=True)
def interpolated_gain(table, gains, nodes_per_turn, angles, K, missing) -> int:
    """K (a matrix) := the multilinear interpolation of the table at ``angles`` [rad] (module
    docstring); returns the number of nodes missing from the table, written to the rows of ``missing``
    ((2^d, d) grid indices; K is then incomplete), or -1 if an angle is not finite."""
    d = angles.shape[0]
    step = 2.0 * math.pi / nodes_per_turn
    lower = np.empty(d, dtype=np.int64)
    t = np.empty(d)
    for k in range(d):
        if not math.isfinite(angles[k]):
            return -1
        u = angles[k] / step
        lower[k] = math.floor(u)
        t[k] = u - lower[k]
    for i in range(K.shape[0]):
        for j in range(K.shape[1]):
            K[i, j] = 0.0
    n_missing = 0
    for corner in range(1 << d):
        weight = 1.0
        key = 0
        scale = 1
        for k in range(d):
            c = (corner >> (d - 1 - k)) & 1  # the first angle's bit most significant: itertools.product's order
            weight *= t[k] if c else 1.0 - t[k]
            key += ((lower[k] + c) % nodes_per_turn) * scale
            scale *= nodes_per_turn
        if weight == 0.0:
            continue
        slot = table_slot(table, key)
        if slot < 0:
            for k in range(d):
                missing[n_missing, k] = lower[k] + ((corner >> (d - 1 - k)) & 1)
            n_missing += 1
        elif n_missing == 0:
            for i in range(K.shape[0]):
                for j in range(K.shape[1]):
                    K[i, j] += weight * gains[slot, i, j]
    return n_missing
