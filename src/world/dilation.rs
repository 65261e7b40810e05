//! Box dilations of voxel sets and values: the C-space of the moved body's box. Both are
//! separable, one pass per axis; the boolean dilation's y and z passes slide a count of
//! the set voxels in the window over whole rows at once (a few operations a voxel
//! whatever the window, contiguous in memory).

/// `out[q] = OR mask[q + o]` for offsets `o` in the per-axis windows `(lo, hi)`
/// (inclusive; voxels outside the grid count as unset).
pub fn dilate_any(dims: [usize; 3], mask: &[bool], windows: [(i64, i64); 3]) -> Vec<bool> {
    let n = dims.iter().product::<usize>();
    assert_eq!(mask.len(), n, "mask must match the grid");
    let mut cur = mask.to_vec();
    if n == 0 {
        return cur;
    }
    let [nx, ny, _] = dims;
    let mut out = vec![false; n];
    for (axis, &window) in windows.iter().enumerate() {
        if window == (0, 0) {
            continue;
        }
        match axis {
            0 => dilate_rows_along_x(&cur, &mut out, nx, window),
            // y: the rows of one slab slide over each other; z: whole slabs do.
            1 => {
                for (slab, out_slab) in cur.chunks(nx * ny).zip(out.chunks_mut(nx * ny)) {
                    slide_rows(slab, out_slab, nx, window);
                }
            }
            _ => slide_rows(&cur, &mut out, nx * ny, window),
        }
        std::mem::swap(&mut cur, &mut out);
    }
    cur
}

/// The x pass: along each contiguous row, a prefix count of the set voxels; a voxel is
/// reached when its window's count is positive.
fn dilate_rows_along_x(mask: &[bool], out: &mut [bool], nx: usize, (wlo, whi): (i64, i64)) {
    let mut prefix = vec![0u32; nx + 1];
    let len = nx as i64;
    for (row, out_row) in mask.chunks(nx).zip(out.chunks_mut(nx)) {
        if !row.contains(&true) {
            out_row.fill(false);
            continue;
        }
        for (t, &m) in row.iter().enumerate() {
            prefix[t + 1] = prefix[t] + m as u32;
        }
        for (t, o) in out_row.iter_mut().enumerate() {
            let from = (t as i64 + wlo).clamp(0, len) as usize;
            let to = (t as i64 + whi + 1).clamp(0, len) as usize;
            *o = to > from && prefix[to] > prefix[from];
        }
    }
}

/// `data` as rows of `width` voxels stacked along one axis: output row t is the OR of
/// input rows t + wlo ..= t + whi (those in range), by a count per column that the window
/// adds its entering row to and takes its leaving row from.
fn slide_rows(data: &[bool], out: &mut [bool], width: usize, (wlo, whi): (i64, i64)) {
    let len = (data.len() / width) as i64;
    let row = |r: i64| &data[r as usize * width..(r as usize + 1) * width];
    // Counts never exceed the number of rows; grid axes are far below 2^16 voxels.
    debug_assert!(len < 1 << 16);
    let mut count = vec![0u16; width];
    for r in wlo.max(0)..=whi.min(len - 1) {
        for (c, &m) in count.iter_mut().zip(row(r)) {
            *c += m as u16;
        }
    }
    for (t, out_row) in (0..len).zip(out.chunks_mut(width)) {
        for (o, &c) in out_row.iter_mut().zip(&count) {
            *o = c > 0;
        }
        let entering = t + 1 + whi;
        if (0..len).contains(&entering) {
            for (c, &m) in count.iter_mut().zip(row(entering)) {
                *c += m as u16;
            }
        }
        let leaving = t + wlo;
        if (0..len).contains(&leaving) {
            for (c, &m) in count.iter_mut().zip(row(leaving)) {
                *c -= m as u16;
            }
        }
    }
}

/// Most distinct values for which [`dilate_max`] takes one boolean dilation per value.
const MAX_LEVELS: usize = 4;

/// `out[q] = max(0, max v[q + o])` for offsets `o` in the per-axis windows (separable).
///
/// Hazard risks take a few distinct values (one per hazard label, often one): the
/// maximum over a window is the largest value `r` with some voxel ≥ `r` in it, so each
/// value costs one boolean dilation of {v ≥ r}. Many values take the sliding maximum.
pub fn dilate_max(dims: [usize; 3], v: &[f32], windows: [(i64, i64); 3]) -> Vec<f32> {
    let mut levels: Vec<f32> = Vec::with_capacity(MAX_LEVELS + 1);
    for &x in v {
        if x > 0.0 && !levels.contains(&x) {
            if levels.len() == MAX_LEVELS {
                return dilate_max_sliding(dims, v, windows);
            }
            levels.push(x);
        }
    }
    levels.sort_unstable_by(f32::total_cmp);
    let mut out = vec![0f32; v.len()];
    for &level in &levels {
        let reached = dilate_any(
            dims,
            &v.iter().map(|&x| x >= level).collect::<Vec<_>>(),
            windows,
        );
        for (o, r) in out.iter_mut().zip(reached) {
            if r {
                *o = level;
            }
        }
    }
    out
}

/// Calls `f(base, stride, len)` for every grid line along `axis` whose coordinates on
/// the other two axes lie in `bbox` (inclusive ranges per axis).
fn for_each_line(
    dims: [usize; 3],
    axis: usize,
    bbox: [(usize, usize); 3],
    mut f: impl FnMut(usize, usize, usize),
) {
    let strides = [1usize, dims[0], dims[0] * dims[1]];
    let (b1, b2) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    if dims.contains(&0) {
        return;
    }
    for outer in bbox[b2].0..=bbox[b2].1 {
        for inner in bbox[b1].0..=bbox[b1].1 {
            f(
                inner * strides[b1] + outer * strides[b2],
                strides[axis],
                dims[axis],
            );
        }
    }
}

/// [`dilate_max`] for any values, one line at a time with the van Herk / Gil-Werman
/// sliding maximum: three comparisons a voxel whatever the window.
fn dilate_max_sliding(dims: [usize; 3], v: &[f32], windows: [(i64, i64); 3]) -> Vec<f32> {
    let strides = [1usize, dims[0], dims[0] * dims[1]];
    let coords = |idx: usize| [idx % dims[0], (idx / dims[0]) % dims[1], idx / strides[2]];
    // Only lines through the box of non-zero cells carry anything (hazards are small):
    // the box grows by the window along each axis as the passes run.
    let mut bbox = [(usize::MAX, 0usize); 3];
    for (idx, _) in v.iter().enumerate().filter(|(_, x)| **x > 0.0) {
        let c = coords(idx);
        for a in 0..3 {
            bbox[a] = (bbox[a].0.min(c[a]), bbox[a].1.max(c[a]));
        }
    }
    let mut cur: Vec<f32> = v.iter().map(|&x| x.max(0.0)).collect();
    if bbox[0].0 == usize::MAX {
        return cur;
    }
    let mut line = SlidingMax::default();
    for a in 0..3 {
        let (wlo, whi) = windows[a];
        if wlo == 0 && whi == 0 {
            continue;
        }
        let mut next = vec![0f32; cur.len()];
        for_each_line(dims, a, bbox, |base, stride, len| {
            // Most lines are free air (all 0): their output is 0 already.
            if (0..len).all(|t| cur[base + t * stride] <= 0.0) {
                return;
            }
            line.run(&cur, base, stride, len, wlo, whi);
            for (t, m) in line.out.iter().enumerate() {
                next[base + t * stride] = *m;
            }
        });
        cur = next;
        // A non-zero cell s reaches the outputs t with s ∈ [t + wlo, t + whi].
        let last = dims[a] as i64 - 1;
        bbox[a] = (
            (bbox[a].0 as i64 - whi).clamp(0, last) as usize,
            (bbox[a].1 as i64 - wlo).clamp(0, last) as usize,
        );
    }
    cur
}

/// Buffers of the sliding maximum over one grid line.
#[derive(Default)]
struct SlidingMax {
    padded: Vec<f32>,
    prefix: Vec<f32>,
    suffix: Vec<f32>,
    out: Vec<f32>,
}

impl SlidingMax {
    /// `out[t] = max(0, max line[t + wlo ..= t + whi])` for the `len` samples of `v` at
    /// `base + t·stride` (samples outside the line count as 0).
    fn run(&mut self, v: &[f32], base: usize, stride: usize, len: usize, wlo: i64, whi: i64) {
        let k = (whi - wlo + 1).max(1) as usize;
        // Zero padding wide enough for any window position: index `pad + t` holds sample t.
        let pad = wlo.unsigned_abs().max(whi.unsigned_abs()) as usize;
        let total = len + 2 * pad;
        self.padded.clear();
        self.padded.resize(total, 0.0);
        for t in 0..len {
            self.padded[pad + t] = v[base + t * stride];
        }
        self.prefix.resize(total, 0.0);
        self.suffix.resize(total, 0.0);
        // Running maxima within blocks of k, forwards and backwards (no division in the
        // loops: block by block).
        for (x, (p, q)) in self
            .padded
            .chunks(k)
            .zip(self.prefix.chunks_mut(k).zip(self.suffix.chunks_mut(k)))
        {
            let mut m = f32::NEG_INFINITY;
            for (xi, pi) in x.iter().zip(p.iter_mut()) {
                m = m.max(*xi);
                *pi = m;
            }
            let mut m = f32::NEG_INFINITY;
            for (xi, qi) in x.iter().zip(q.iter_mut()).rev() {
                m = m.max(*xi);
                *qi = m;
            }
        }
        self.out.clear();
        for t in 0..len {
            let s = (pad as i64 + t as i64 + wlo) as usize;
            let e = s + k - 1;
            self.out.push(self.suffix[s].max(self.prefix[e]).max(0.0));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both dilations equal the direct definition on random grids and windows (lopsided,
    /// one-sided, wider than the grid), with few distinct values and with many.
    #[test]
    fn dilations_match_the_definition() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        for case in 0..80 {
            let dims = [
                1 + (next() % 9) as usize,
                1 + (next() % 7) as usize,
                1 + (next() % 6) as usize,
            ];
            let n = dims[0] * dims[1] * dims[2];
            // Even cases: up to MAX_LEVELS values; odd: many (the sliding maximum).
            let values = if case % 2 == 0 {
                1 + case % MAX_LEVELS as u64
            } else {
                100
            };
            let v: Vec<f32> = (0..n)
                .map(|_| match next() % 3 {
                    0 => (1 + next() % values) as f32 / values as f32,
                    1 => -0.5,
                    _ => 0.0,
                })
                .collect();
            let mut w = || {
                let lo = -((next() % 5) as i64);
                let hi = (next() % 12) as i64 - 2;
                (lo.min(hi), hi.max(lo))
            };
            let windows = [w(), w(), w()];
            let got = dilate_max(dims, &v, windows);
            let mask: Vec<bool> = v.iter().map(|&x| x > 0.0).collect();
            let got_any = dilate_any(dims, &mask, windows);
            for idx in 0..n {
                let c = [
                    idx % dims[0],
                    (idx / dims[0]) % dims[1],
                    idx / (dims[0] * dims[1]),
                ];
                let mut want = 0f32;
                for dz in windows[2].0..=windows[2].1 {
                    for dy in windows[1].0..=windows[1].1 {
                        for dx in windows[0].0..=windows[0].1 {
                            let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                            if (0..3).all(|a| q[a] >= 0 && q[a] < dims[a] as i64) {
                                let j = q[0] as usize
                                    + dims[0] * (q[1] as usize + dims[1] * q[2] as usize);
                                want = want.max(v[j]);
                            }
                        }
                    }
                }
                let at = format!("case {case} dims {dims:?} windows {windows:?} at {c:?}");
                assert_eq!(got[idx], want, "{at}");
                assert_eq!(got_any[idx], want > 0.0, "boolean, {at}");
            }
        }
    }
}
