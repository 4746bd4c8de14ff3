"""Stress fibers traced in an actin image: bright lines become polylines (``femfib trace``).

The steps, each a small function below:

1. **Ridge filter.** The image (values in [0, 1], bright fibers on a darker background) is filtered
   for bright line-like structures of about the fiber's width w (pixels): scikit-image's ``sato``
   (default), ``meijering`` or ``frangi`` at the scales σ = w/4, w/2, 3w/4 (the Hessian's smaller
   eigenvalue across the line; a line of Gaussian profile of width w peaks near σ = w/2). Its
   response R is scaled by a robust noise level of the image, so that one threshold serves every
   contrast: foreground is R > ``threshold`` · (median R + 4 MAD R) over the pixels the mask keeps,
   then regions smaller than a line of length w are dropped.
2. **Skeleton graph.** The foreground is thinned to one-pixel lines
   (``skimage.morphology.skeletonize``). A skeleton pixel with three or more 8-neighbours is a
   junction; touching junction pixels form one junction; the other pixels form branches (simple
   paths between junctions or free ends). Branches shorter than the fiber width hanging from a
   junction (spurs of the thinning) are pruned, and junctions joined by a branch shorter than 2.5 w
   (a crossing at a shallow angle thins into two junctions) are merged.
3. **Junctions split fibers.** At each junction the branches leaving it are paired by straightness:
   the pair whose outgoing directions (fitted over w to 4w pixels from the junction) are most nearly
   opposite is joined first, while they turn by less than ``max_turn`` degrees; a branch left
   unpaired ends at the junction. Chains of joined branches are the fibers; a chain that closes on
   itself is a closed fiber.
4. **Polylines.** Each fiber's pixels are resampled every pixel, smoothed along their length
   (Gaussian, σ = ``smoothing`` pixels; open ends extended by point reflection, so a straight end
   stays straight and in place), each free end extended along its tangent to where the ridge
   response falls to half the threshold (the thinning retracts ends by about half a width), and
   resampled every ``spacing`` pixels. Fibers shorter than ``min_length`` pixels are dropped.

Coordinates are (row, column) of the image in pixels, fractional; :func:`to_scene` maps them as a
``domain.shape = "mask"`` domain maps pixels (:func:`femfib.geometry.mask.pixel_centres`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from femfib.geometry.mask import pixel_centres

__all__ = ["TracedFiber", "FiberTrace", "trace_fibers", "to_scene", "RIDGE_FILTERS"]

#: the ridge filters `trace_fibers` offers (scikit-image functions, bright ridges)
RIDGE_FILTERS = ("sato", "meijering", "frangi")
#: the response is scaled by its noise level, but by at least this fraction of its 99.9th percentile
FLOOR = 0.05


@dataclass(frozen=True, eq=False)
class TracedFiber:
    """One traced fiber: its polyline (n, 2) in (row, column) pixels, and whether it closes on itself."""

    points: np.ndarray
    closed: bool = False

    @property
    def length(self) -> float:
        P = np.vstack([self.points, self.points[:1]]) if self.closed else self.points
        return float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))


@dataclass(frozen=True, eq=False)
class FiberTrace:
    """What :func:`trace_fibers` found: the fibers (longest first), the scaled ridge response, the
    foreground threshold on it, the skeleton, and how many junctions it had."""

    fibers: tuple[TracedFiber, ...]
    ridge: np.ndarray
    threshold: float
    skeleton: np.ndarray
    n_junctions: int


# ----------------------------------------------------------------------------- 1. ridge filter


def ridge_response(image: np.ndarray, width: float, filter: str = "sato", mask=None) -> np.ndarray:
    """The bright-ridge response of `image` at the scales of a fiber `width` pixels wide, divided by
    its noise level (median + 4 MAD over the pixels `mask` keeps): about 1 or below on background."""
    from skimage import filters

    if filter not in RIDGE_FILTERS:
        raise ValueError(f"unknown ridge filter '{filter}'; choose one of {', '.join(RIDGE_FILTERS)}")
    sigmas = [max(0.5, f * width) for f in (0.25, 0.5, 0.75)]
    img = np.asarray(image, float)
    if filter == "frangi":
        R = filters.frangi(img, sigmas=sigmas, black_ridges=False)
    else:
        R = getattr(filters, filter)(img, sigmas=sigmas, black_ridges=False, mode="reflect")
    R = np.nan_to_num(R, nan=0.0)
    keep = R[mask] if mask is not None else R.ravel()
    med = float(np.median(keep))
    mad = float(np.median(np.abs(keep - med)))
    # the noise level, but at least a twentieth of the strongest ridges (a noise-free image has none)
    level = max(med + 4.0 * 1.4826 * mad, FLOOR * float(np.percentile(keep, 99.9)))
    return R / level if level > 0 else R


# ----------------------------------------------------------------------------- 2. skeleton graph

_NEIGHBOURS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]


def _degree(skel: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    k = np.ones((3, 3), int)
    k[1, 1] = 0
    return ndimage.convolve(skel.astype(int), k, mode="constant") * skel


@dataclass
class _Branch:
    pixels: np.ndarray  # (n, 2) integer (row, col), in order
    ends: list  # [junction id or None, junction id or None] at pixels[0], pixels[-1]
    cycle: bool = False

    @property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.pixels, axis=0), axis=1))) if len(self.pixels) > 1 else 0.0


def skeleton_graph(skel: np.ndarray):
    """(branches, junction centres): the skeleton's junctions (touching pixels with 3+ neighbours,
    one junction each group) and the branches between them, each an ordered pixel path with the
    junction (or None: a free end) at each end."""
    from scipy import ndimage

    deg = _degree(skel)
    junction_px = skel & (deg >= 3)
    jlab, nj = ndimage.label(junction_px, structure=np.ones((3, 3), bool))
    centres = [np.array(c, float) for c in ndimage.center_of_mass(junction_px, jlab, range(1, nj + 1))]
    path_px = skel & ~junction_px
    plab, npaths = ndimage.label(path_px, structure=np.ones((3, 3), bool))
    H, W = skel.shape
    branches = []
    objects = ndimage.find_objects(plab)
    for k, sl in enumerate(objects, start=1):
        rr, cc = np.nonzero(plab[sl] == k)
        pix = set(zip((rr + sl[0].start).tolist(), (cc + sl[1].start).tolist()))

        def nbrs(p, pix=pix):
            return [(p[0] + dr, p[1] + dc) for dr, dc in _NEIGHBOURS if (p[0] + dr, p[1] + dc) in pix]

        ends = [p for p in pix if len(nbrs(p)) <= 1]
        start = min(ends) if ends else min(pix)
        order, seen = [start], {start}
        while True:
            nxt = [q for q in nbrs(order[-1]) if q not in seen]
            if not nxt:
                break
            # prefer the 4-neighbour (a staircase's corner pixel is a neighbour of both its sides)
            q = min(nxt, key=lambda q: abs(q[0] - order[-1][0]) + abs(q[1] - order[-1][1]))
            order.append(q)
            seen.add(q)
        P = np.array(order, int)
        cycle = not ends and len(P) > 2

        def junction_at(p):
            js = {
                int(jlab[p[0] + dr, p[1] + dc])
                for dr, dc in _NEIGHBOURS
                if 0 <= p[0] + dr < H and 0 <= p[1] + dc < W and jlab[p[0] + dr, p[1] + dc]
            }
            return sorted(js)

        j0, j1 = junction_at(tuple(P[0])), junction_at(tuple(P[-1]))
        if cycle:
            branches.append(_Branch(P, [None, None], cycle=True))
        elif len(P) == 1:  # one pixel touching one junction, or between two
            branches.append(_Branch(P, [j0[0] - 1 if j0 else None, j0[1] - 1 if len(j0) > 1 else None]))
        else:
            branches.append(_Branch(P, [j0[0] - 1 if j0 else None, j1[0] - 1 if j1 else None]))
    return branches, centres


def _merge_junctions(branches: list[_Branch], centres: list, merge_length: float):
    """Junctions joined by a branch shorter than merge_length become one (at their mean)."""
    parent = list(range(len(centres)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    keep = []
    for b in branches:
        a, c = b.ends
        if a is not None and c is not None and a != c and b.length < merge_length:
            parent[find(a)] = find(c)
        else:
            keep.append(b)
    groups: dict[int, list[int]] = {}
    for i in range(len(centres)):
        groups.setdefault(find(i), []).append(i)
    new_id = {r: k for k, r in enumerate(groups)}
    new_centres = [np.mean([centres[i] for i in members], axis=0) for members in groups.values()]
    for b in keep:
        b.ends = [None if e is None else new_id[find(e)] for e in b.ends]
    # a branch whose two ends are now the same junction and that is short is a loop of the thinning
    keep = [b for b in keep if not (b.ends[0] is not None and b.ends[0] == b.ends[1] and b.length < merge_length)]
    return keep, new_centres


def _prune_spurs(branches: list[_Branch], spur_length: float) -> list[_Branch]:
    """Drop branches with one free end and one junction end shorter than spur_length, repeatedly
    (a junction left with two branches then simply joins them)."""
    while True:
        count: dict[int, int] = {}
        for b in branches:
            for e in b.ends:
                if e is not None:
                    count[e] = count.get(e, 0) + 1
        drop = [
            b
            for b in branches
            if (b.ends[0] is None) != (b.ends[1] is None)
            and b.length < spur_length
            and count[b.ends[0] if b.ends[0] is not None else b.ends[1]] >= 3
        ]
        if not drop:
            return branches
        shortest = min(drop, key=lambda b: b.length)  # one at a time: pruning changes the counts
        branches = [b for b in branches if b is not shortest]


# ----------------------------------------------------------------------------- 3. pairing at junctions


def _outgoing(points: np.ndarray, near: float, far: float) -> np.ndarray:
    """The unit direction of a path leaving its first point, fitted over arc lengths near..far."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    sel = (s >= min(near, 0.5 * s[-1])) & (s <= far)
    Q = points[sel] if sel.sum() >= 2 else points
    if len(Q) < 2:
        return np.zeros(2)
    d = Q - Q.mean(axis=0)
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    v = vt[0]
    if np.dot(Q[-1] - Q[0], v) < 0:
        v = -v
    return v


def _pairs(directions: list[tuple[int, np.ndarray]], max_turn: float) -> list[tuple[int, int]]:
    """Greedy pairing of the branch ends at a junction: most nearly opposite first, while the turn
    between them is below max_turn degrees."""
    limit = -math.cos(math.radians(max_turn))
    cand = []
    for i in range(len(directions)):
        for j in range(i + 1, len(directions)):
            cand.append((float(np.dot(directions[i][1], directions[j][1])), i, j))
    cand.sort()
    used, out = set(), []
    for dot, i, j in cand:
        if dot > limit:
            break
        if i in used or j in used:
            continue
        used.update((i, j))
        out.append((directions[i][0], directions[j][0]))
    return out


def _chains(branches: list[_Branch], centres: list, width: float, max_turn: float):
    """The fibers as chains of branches joined at junctions: (points (n, 2), closed, (first end
    free, last end free)); an end on a junction the fiber does not cross is the junction's centre."""
    # branch end (b, 0|1) -> its partner end through a junction
    partner: dict[tuple[int, int], tuple[int, int]] = {}
    at: dict[int, list[tuple[int, int]]] = {}
    for k, b in enumerate(branches):
        for side, e in enumerate(b.ends):
            if e is not None:
                at.setdefault(e, []).append((k, side))

    def leaving(end):
        k, side = end
        P = branches[k].pixels.astype(float)
        P = P if side == 0 else P[::-1]
        return np.vstack([centres[branches[k].ends[side]], P])

    for ends in at.values():
        if len(ends) == 2 and ends[0][0] != ends[1][0]:
            pairs = [(ends[0], ends[1])]  # a junction left with two branches (spurs pruned) joins them
        else:
            dirs = [(e, _outgoing(leaving(e), width, 4.0 * width)) for e in ends]
            pairs = _pairs(dirs, max_turn)
        for a, c in pairs:
            partner[a], partner[c] = c, a

    gap = 1.5 * width  # the thinning bends branches toward each other this close to a junction

    def oriented(k, side):
        """Branch k's pixels entering at end `side`, less those within `gap` of a junction it is
        joined through (the fiber goes straight across: the smoothing joins the two sides)."""
        b = branches[k]
        P = b.pixels.astype(float) if side == 0 else b.pixels[::-1].astype(float)
        keep = np.ones(len(P), bool)
        for end, j in (((k, side), b.ends[side]), ((k, 1 - side), b.ends[1 - side])):
            if end in partner:
                keep &= np.linalg.norm(P - centres[j], axis=1) >= gap
        return P[keep] if keep.any() else P[len(P) // 2 : len(P) // 2 + 1]

    def walk(k, side):
        """From branch k entering at end `side`, following partners: (points, closed, visited,
        whether the first and the last end are free ends)."""
        first, visited, pts = (k, side), [], []
        j_first = branches[k].ends[side]
        if j_first is not None and (k, side) not in partner:  # ends on a junction it does not cross
            pts.append(centres[j_first][None, :])
        while True:
            visited.append(k)
            pts.append(oriented(k, side))
            out_end = (k, 1 - side)
            if out_end not in partner:
                j_last = branches[k].ends[1 - side]
                if j_last is not None:
                    pts.append(centres[j_last][None, :])
                return np.vstack(pts), False, visited, (j_first is None, j_last is None)
            k, side = partner[out_end]
            if (k, side) == first:
                return np.vstack(pts), True, visited, (False, False)
            if k in visited:  # a chain that runs into itself: it stops there
                return np.vstack(pts), False, visited, (j_first is None, False)

    done: set[int] = set()
    out = []
    for k, b in enumerate(branches):  # chains from an end with no partner
        for side in (0, 1):
            if k in done or b.cycle or (k, side) in partner:
                continue
            P, closed, visited, free = walk(k, side)
            done.update(visited)
            out.append((P, closed, free))
    for k, b in enumerate(branches):  # what is left is closed: rings of branches, or a lone cycle
        if k in done:
            continue
        done.add(k)
        if b.cycle:
            out.append((b.pixels.astype(float), True, (False, False)))
            continue
        P, closed, visited, free = walk(k, 0)
        done.update(visited)
        out.append((P, closed, free))
    return out


# ----------------------------------------------------------------------------- 4. polylines


def _arc(P: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])


def _resample(P: np.ndarray, spacing: float, closed: bool = False) -> np.ndarray:
    Q = np.vstack([P, P[:1]]) if closed else P
    s = _arc(Q)
    if s[-1] <= 0:
        return P[:1]
    n = max(2, int(round(s[-1] / spacing)) + (0 if closed else 1))
    t = np.linspace(0.0, s[-1], n, endpoint=not closed)
    return np.column_stack([np.interp(t, s, Q[:, 0]), np.interp(t, s, Q[:, 1])])


def _dedupe(P: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9])
    return P[keep]


def smooth_polyline(P: np.ndarray, sigma: float, closed: bool = False) -> np.ndarray:
    """P resampled every pixel and smoothed along its length (Gaussian, σ in pixels); an open end is
    extended by point reflection (2 P₀ − P_k), which keeps a straight line straight and in place."""
    from scipy.ndimage import gaussian_filter1d

    Q = _resample(_dedupe(P), 1.0, closed)
    if sigma <= 0 or len(Q) < 3:
        return Q
    if closed:
        return np.column_stack([gaussian_filter1d(Q[:, i], sigma, mode="wrap") for i in (0, 1)])
    pad = min(len(Q) - 1, int(math.ceil(4 * sigma)))
    head = 2 * Q[0] - Q[pad:0:-1]
    tail = 2 * Q[-1] - Q[-2 : -pad - 2 : -1]
    E = np.vstack([head, Q, tail])
    S = np.column_stack([gaussian_filter1d(E[:, i], sigma, mode="nearest") for i in (0, 1)])
    return S[pad : pad + len(Q)]


def _sample(R: np.ndarray, P: np.ndarray) -> np.ndarray:
    from scipy.ndimage import map_coordinates

    return map_coordinates(R, np.asarray(P, float).T, order=1, mode="constant", cval=0.0)


def centre_on_ridge(P: np.ndarray, R: np.ndarray, width: float) -> np.ndarray:
    """Each point of P moved across the polyline (along its normal) to the ridge's crest: the
    maximum of R sampled every quarter pixel within half a width, refined by a parabola through it
    and its neighbours. Skeleton pixels sit on whole pixels and the thinning bends near ends and
    borders; the crest is sub-pixel."""
    if len(P) < 3:
        return P
    T = np.gradient(P, axis=0)
    T /= np.maximum(np.linalg.norm(T, axis=1, keepdims=True), 1e-12)
    N = np.column_stack([-T[:, 1], T[:, 0]])
    h = 0.25
    offs = np.arange(-0.5 * width, 0.5 * width + h / 2, h)
    Q = P[:, None, :] + offs[None, :, None] * N[:, None, :]
    vals = _sample(R, Q.reshape(-1, 2)).reshape(len(P), len(offs))
    k = np.argmax(vals, axis=1)
    inner = (k > 0) & (k < len(offs) - 1)
    kk = np.clip(k, 1, len(offs) - 2)
    rows = np.arange(len(P))
    a, b, c = vals[rows, kk - 1], vals[rows, kk], vals[rows, kk + 1]
    den = a - 2 * b + c
    frac = np.where(inner & (den < 0), 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
    shift = offs[k] + h * frac
    # a crest at the window's edge is another fiber's, or none: the point stays
    shift = np.where(inner & (vals[rows, k] > 0), shift, 0.0)
    return P + shift[:, None] * N


def _cut(P: np.ndarray, s: np.ndarray, t: float) -> np.ndarray:
    """P up to arc length t (s: P's arc lengths), its last point interpolated."""
    keep = s < t
    end = np.array([np.interp(t, s, P[:, 0]), np.interp(t, s, P[:, 1])])
    return np.vstack([P[keep], end])


def _fit_end(P: np.ndarray, R: np.ndarray, width: float) -> np.ndarray:
    """P with its last end placed where the ridge response along the fiber falls to half its level
    near the end (the median over 1..4 widths in from the end): a line blurred by the optics has its
    end at half its plateau. The thinning bends and retracts the last width of a skeleton, and a
    bright fiber's foreground reaches beyond its end: the last width is cut off, and the end found
    along the tangent of the width before it, on to 3 widths beyond, or back along the fiber."""
    s = _arc(P)
    L = s[-1]
    if L < 4.0 * width:
        return P
    inner = (s >= L - 4.0 * width) & (s <= L - width)
    plateau = float(np.median(_sample(R, P[inner]))) if inner.sum() >= 2 else 0.0
    if not plateau > 0:
        return P
    base = _cut(P, s, L - width)
    sb = _arc(base)
    # outward: the direction from the point 3 widths in to the cut end, fitted on that stretch
    d = -_outgoing(base[::-1], 0.0, 3.0 * width)
    if not np.any(d):
        return P
    back = min(2.0 * width, 0.5 * sb[-1])
    t_in = np.arange(sb[-1] - back, sb[-1], 0.5)
    inside = np.column_stack([np.interp(t_in, sb, base[:, 0]), np.interp(t_in, sb, base[:, 1])])
    t_out = np.arange(0.0, 4.0 * width + 0.25, 0.5)
    outside = base[-1] + t_out[:, None] * d[None, :]
    t = np.concatenate([t_in, sb[-1] + t_out])
    vals = _sample(R, np.vstack([inside, outside]))
    half = 0.5 * plateau
    below = np.nonzero(vals < half)[0]
    below = below[below > 0]
    if not len(below):
        return np.vstack([base, outside[-1]])
    k = int(below[0])
    v0, v1 = vals[k - 1], vals[k]
    t_end = t[k - 1] + (t[k] - t[k - 1]) * (v0 - half) / max(v0 - v1, 1e-12)
    if t_end >= sb[-1]:
        return np.vstack([base, base[-1] + (t_end - sb[-1]) * d])
    return _cut(base, sb, t_end)


def _end_tangent(P: np.ndarray, width: float) -> np.ndarray:
    """The outward unit tangent at P's last point, fitted over the last 2 widths."""
    return -_outgoing(P[::-1], 0.0, 2.0 * width)


def link_gaps(lines: list, width: float, max_turn: float) -> list:
    """Fibers whose free ends face each other across a gap (a dim stretch, noise) joined: ends at
    most 3 widths apart, the gap turning from each end's tangent by less than max_turn / 2 degrees;
    nearest pairs first. lines: [(points, closed, (first end free, last end free))]."""
    lines = [list(x) for x in lines]
    cos_lim = math.cos(math.radians(0.5 * max_turn))
    while True:
        best = None
        ends = []
        for i, (P, closed, free) in enumerate(lines):
            if closed or len(P) < 2:
                continue
            if free[1]:
                ends.append((i, 1, P[-1], _end_tangent(P, width)))
            if free[0]:
                ends.append((i, 0, P[0], _end_tangent(P[::-1], width)))
        for a in range(len(ends)):
            for b in range(a + 1, len(ends)):
                (i, si, pa, ta), (j, sj, pb, tb) = ends[a], ends[b]
                if i == j:
                    continue
                g = pb - pa
                dist = float(np.linalg.norm(g))
                if dist > 3.0 * width:
                    continue
                if dist > 1e-9:
                    u = g / dist
                    if np.dot(ta, u) < cos_lim or np.dot(tb, -u) < cos_lim:
                        continue
                if best is None or dist < best[0]:
                    best = (dist, i, si, j, sj)
        if best is None:
            return [tuple(x) for x in lines]
        _, i, si, j, sj = best
        Pi, _, fi = lines[i]
        Pj, _, fj = lines[j]
        if si == 0:  # i's joined end last
            Pi, fi = Pi[::-1], (fi[1], fi[0])
        if sj == 1:  # j's joined end first
            Pj, fj = Pj[::-1], (fj[1], fj[0])
        joined = [np.vstack([Pi, Pj]), False, (fi[0], fj[1])]
        lines = [x for k, x in enumerate(lines) if k not in (i, j)] + [joined]


def trace_fibers(
    image: np.ndarray,
    width: float = 3.0,
    min_length: float = 10.0,
    mask: np.ndarray | None = None,
    threshold: float = 1.0,
    filter: str = "sato",
    max_turn: float = 40.0,
    smoothing: float = 2.0,
    spacing: float = 2.0,
) -> FiberTrace:
    """The bright line-like fibers of `image` (2-D, values in [0, 1]) as polylines in pixels.

    width: the fibers' width in pixels; min_length: fibers shorter than this (pixels) are dropped;
    mask: a boolean image, fibers are traced where it is true only; threshold: the foreground
    threshold on the ridge response in units of its noise level; filter: sato | meijering | frangi;
    max_turn: the largest turn (degrees) at which two branches meeting at a junction are one fiber;
    smoothing: σ (pixels) of the smoothing along each fiber; spacing: between output points (pixels).
    """
    from scipy import ndimage
    from skimage.morphology import remove_small_objects, skeletonize

    img = np.asarray(image, float)
    if img.ndim != 2:
        raise ValueError(f"trace_fibers needs a 2-D image, got shape {img.shape}")
    keep = None if mask is None else np.asarray(mask, bool)
    if keep is not None and keep.shape != img.shape:
        raise ValueError(f"the mask's shape {keep.shape} is not the image's {img.shape}")
    R = ridge_response(img, width, filter, keep)
    fg = R > threshold
    if keep is not None:
        fg &= keep
    # regions smaller than a short piece of fiber are noise
    fg = remove_small_objects(fg, max_size=max(4, int(width * width)))
    fg = ndimage.binary_closing(fg, structure=np.ones((3, 3), bool)) & (keep if keep is not None else True)
    skel = skeletonize(fg)
    branches, centres = skeleton_graph(skel)
    n_junctions = len(centres)
    branches, centres = _merge_junctions(branches, centres, 2.5 * width)
    branches = _prune_spurs(branches, max(2.0 * width, 4.0))
    R_end = R if keep is None else np.where(keep, R, 0.0)
    lines = []
    for P, closed, (free_first, free_last) in _chains(branches, centres, width, max_turn):
        if len(P) < 2:
            continue
        S = smooth_polyline(P, smoothing, closed)
        S = smooth_polyline(centre_on_ridge(S, R_end, width), 0.5 * smoothing, closed)
        if free_last and len(S) >= 2:
            S = _fit_end(S, R_end, width)
        if free_first and len(S) >= 2:
            S = _fit_end(S[::-1], R_end, width)[::-1]
        lines.append((S, closed, (free_first, free_last)))
    fibers = []
    for S, closed, _ in link_gaps(lines, width, max_turn):
        S = _resample(S, spacing, closed)
        f = TracedFiber(S, closed)
        if f.length >= min_length and len(S) >= 2:
            fibers.append(f)
    fibers.sort(key=lambda f: -f.length)
    return FiberTrace(tuple(fibers), R, float(threshold), skel, n_junctions)


def to_scene(points_rc: np.ndarray, image_height: int, pixel_size: float, origin=(0.0, 0.0)) -> np.ndarray:
    """Pixel (row, column) positions as scene (x, y), as a mask domain maps its pixels."""
    return pixel_centres(points_rc, image_height, pixel_size, origin)
