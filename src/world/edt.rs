//! Exact Euclidean distance transforms on voxel grids: Felzenszwalb & Huttenlocher's
//! linear-time lower envelope of parabolas, applied separably along x, y and z.
//!
//! The transform also carries, for every voxel, the flat index of its nearest site (the
//! *feature transform*), which the hazard field uses to read the risk r(q) of the nearest
//! hazard. Distances are between voxel centres, in cells; callers scale by the cell size.
//! The z pass sweeps whole slabs; the x and y passes of each xy slab run on one core,
//! the threads claiming slabs as they go.
//!
//! [`edt_to_other_side`] is the two transforms a signed distance needs (outside a region
//! to it, inside it to the outside) in one: each voxel's envelope work is done once, on
//! the side it lies.

/// Squared distance of a voxel with no site in its connected grid.
pub const FAR: f32 = f32::INFINITY;
/// Feature index of a voxel with no site.
pub const NO_SITE: u32 = u32::MAX;

/// Result of [`edt`]: squared distances (cells²) and nearest-site indices.
pub struct DistanceTransform {
    pub sq_dist: Vec<f32>,
    /// Present when asked for with `features = true`.
    pub nearest: Option<Vec<u32>>,
}

/// Distance from every voxel to the nearest `site` voxel (squared, in cells²).
///
/// The first pass runs along z on the binary sites as two sweeps over whole xy slabs
/// (contiguous rows, no parabolas needed for 0/∞ input); the x and y passes both stay
/// inside one slab, so the slabs are shared by up to `threads` threads (grids under
/// 2^15 voxels stay on this one) and transformed in place.
pub fn edt(dims: [usize; 3], site: &[bool], features: bool, threads: usize) -> DistanceTransform {
    let n = dims.iter().product::<usize>();
    assert_eq!(site.len(), n, "site mask must match the grid");
    let mut f = vec![FAR; n];
    let mut feat: Option<Vec<u32>> = features.then(|| vec![NO_SITE; n]);
    if n > 0 {
        column_pass(dims, site, &mut f, feat.as_deref_mut());
        slab_passes(dims, &mut f, feat.as_deref_mut(), None, threads);
    }
    DistanceTransform {
        sq_dist: f,
        nearest: feat,
    }
}

/// Squared distance (cells²) from every voxel to the nearest voxel on the other side of
/// the region `inside`: for a voxel outside, [`edt`] of `inside`; for one inside, `edt`
/// of its complement. [`FAR`] where the other side is empty.
///
/// Exactly those two transforms, in one: a line of either transform splits at its sites
/// (see [`Scratch::run`]), and the sites of one are the voxels the other computes, so a
/// line splits into runs of one side each, bounded by voxels of the other, and every
/// voxel takes part in the envelope of its own side only. Threads as for [`edt`].
pub fn edt_to_other_side(dims: [usize; 3], inside: &[bool], threads: usize) -> Vec<f32> {
    let n = dims.iter().product::<usize>();
    assert_eq!(inside.len(), n, "region mask must match the grid");
    let mut f = vec![FAR; n];
    if n > 0 {
        column_pass_to_other_side(dims, inside, &mut f);
        slab_passes(dims, &mut f, None, Some(inside), threads);
    }
    f
}

/// Pass z on the binary sites, forward then backward: the squared distance to the
/// nearest site above or below in each column (and that site), sweeping whole xy slabs.
fn column_pass(dims: [usize; 3], site: &[bool], f: &mut [f32], mut feat: Option<&mut [u32]>) {
    let [nx, ny, nz] = dims;
    let slab = nx * ny;
    let mut last = vec![u32::MAX; slab];
    for k in 0..nz {
        let row = k * slab..(k + 1) * slab;
        for (c, (&s, out)) in site[row.clone()]
            .iter()
            .zip(&mut f[row.clone()])
            .enumerate()
        {
            if s {
                last[c] = k as u32;
            }
            if last[c] != u32::MAX {
                let d = (k as u32 - last[c]) as f32;
                *out = d * d;
            }
        }
        if let Some(ft) = feat.as_deref_mut() {
            for (c, out) in ft[row].iter_mut().enumerate() {
                if last[c] != u32::MAX {
                    *out = last[c] * slab as u32 + c as u32;
                }
            }
        }
    }
    last.fill(u32::MAX);
    for k in (0..nz).rev() {
        let row = k * slab..(k + 1) * slab;
        for (c, l) in last.iter_mut().enumerate() {
            let i = row.start + c;
            if site[i] {
                *l = k as u32;
            }
            if *l != u32::MAX {
                let d = (*l - k as u32) as f32;
                if d * d < f[i] {
                    f[i] = d * d;
                    if let Some(ft) = feat.as_deref_mut() {
                        ft[i] = *l * slab as u32 + c as u32;
                    }
                }
            }
        }
    }
}

/// Pass z of [`edt_to_other_side`]: the squared distance to the nearest voxel of the
/// other side above or below in each column, sweeping whole xy slabs.
fn column_pass_to_other_side(dims: [usize; 3], inside: &[bool], f: &mut [f32]) {
    let [nx, ny, nz] = dims;
    let slab = nx * ny;
    // The last layer seen of each side, per column (NONE: not yet).
    const NONE: i64 = i64::MIN / 2;
    let mut last = vec![[NONE; 2]; slab];
    for k in 0..nz {
        let row = k * slab..(k + 1) * slab;
        for ((&s, out), l) in inside[row.clone()].iter().zip(&mut f[row]).zip(&mut last) {
            l[s as usize] = k as i64;
            let other = l[!s as usize];
            if other != NONE {
                let d = (k as i64 - other) as f32;
                *out = d * d;
            }
        }
    }
    last.fill([NONE; 2]);
    for k in (0..nz).rev() {
        let row = k * slab..(k + 1) * slab;
        for ((&s, out), l) in inside[row.clone()].iter().zip(&mut f[row]).zip(&mut last) {
            l[s as usize] = k as i64;
            let other = l[!s as usize];
            if other != NONE {
                let d = (other - k as i64) as f32;
                *out = out.min(d * d);
            }
        }
    }
}

/// Passes x and y, slab by slab, in place, on up to `threads` threads. Lines split at
/// their zeros (sites), or with `sides`, where the side changes.
///
/// The threads claim the slabs a few at a time as they go, not a fixed share each: the
/// two sides of the world run their transforms at once, each on every core, and a
/// thread that the other side's work holds up leaves its slabs to whichever is running
/// (a fixed half each made the sides wait on each other's slowest thread).
fn slab_passes(
    dims: [usize; 3],
    f: &mut [f32],
    feat: Option<&mut [u32]>,
    sides: Option<&[bool]>,
    threads: usize,
) {
    let [nx, ny, nz] = dims;
    let n = nx * ny * nz;
    let slab = nx * ny;
    let threads = if n < 1 << 15 { 1 } else { threads.clamp(1, 8) };
    // Jobs of a few slabs: enough for each thread to claim several, few enough that a
    // claim (a lock) costs nothing beside a job.
    let per_slabs = nz.div_ceil(4 * threads).max(1);
    let per = per_slabs * slab;
    let feat_chunks: Vec<&mut [u32]> = match feat {
        Some(ft) => ft.chunks_mut(per).collect(),
        None => Vec::new(),
    };
    let mut feat_chunks = feat_chunks.into_iter();
    let jobs: Vec<(usize, &mut [f32], &mut [u32])> = f
        .chunks_mut(per)
        .enumerate()
        .map(|(c, fc)| {
            let fc_feat = feat_chunks.next().unwrap_or(&mut [][..]);
            (c * per_slabs, fc, fc_feat)
        })
        .collect();
    let jobs = std::sync::Mutex::new(jobs.into_iter());
    let work = || {
        let mut pass = SlabPass::new(dims, sides);
        while let Some((first_slab, fc, ft)) = jobs.lock().ok().and_then(|mut j| j.next()) {
            pass.run(first_slab, fc, ft);
        }
    };
    if threads == 1 {
        work();
    } else {
        std::thread::scope(|s| {
            for _ in 1..threads {
                s.spawn(work);
            }
            work();
        });
    }
}

/// One thread's buffers for passes x and y over its slabs.
struct SlabPass<'a> {
    dims: [usize; 3],
    sides: Option<&'a [bool]>,
    scratch: Scratch,
    block_f: Vec<f32>,
    block_feat: Vec<u32>,
    block_side: Vec<bool>,
}

impl<'a> SlabPass<'a> {
    fn new(dims: [usize; 3], sides: Option<&'a [bool]>) -> Self {
        let [nx, ny, _] = dims;
        let width = COLUMN_BLOCK.min(nx);
        Self {
            dims,
            sides,
            scratch: Scratch::new(nx.max(ny)),
            block_f: vec![0f32; width * ny],
            block_feat: Vec::new(),
            block_side: vec![false; if sides.is_some() { width * ny } else { 0 }],
        }
    }

    /// Passes x and y over the slabs of `f` (and `ft`, empty without features), the
    /// first of them slab `first_slab` of the grid.
    fn run(&mut self, first_slab: usize, f: &mut [f32], ft: &mut [u32]) {
        let [nx, ny, _] = self.dims;
        let slab = nx * ny;
        // The y pass reads a block of columns at a time, the block's stretch of each row
        // (a cache line), and writes it back the same way; gathered column by column,
        // each element was a row away (both transforms ~4 % faster on 96-voxel grids).
        let width = COLUMN_BLOCK.min(nx);
        if !ft.is_empty() && self.block_feat.is_empty() {
            self.block_feat = vec![0u32; width * ny];
        }
        for (k, fs) in f.chunks_mut(slab).enumerate() {
            let fts = if ft.is_empty() {
                &mut [][..]
            } else {
                &mut ft[k * slab..(k + 1) * slab]
            };
            let ss = self
                .sides
                .map(|s| &s[(first_slab + k) * slab..(first_slab + k + 1) * slab]);
            for j in 0..ny {
                let row = j * nx..(j + 1) * nx;
                let fr = if fts.is_empty() {
                    &mut [][..]
                } else {
                    &mut fts[row.clone()]
                };
                self.scratch
                    .run(&mut fs[row.clone()], fr, ss.map(|s| &s[row]));
            }
            for i0 in (0..nx).step_by(width) {
                let columns = i0..(i0 + width).min(nx);
                let w = columns.len();
                gather_columns(fs, nx, columns.clone(), &mut self.block_f);
                if !fts.is_empty() {
                    gather_columns(fts, nx, columns.clone(), &mut self.block_feat);
                }
                if let Some(ss) = ss {
                    gather_columns(ss, nx, columns.clone(), &mut self.block_side);
                }
                for b in 0..w {
                    let line = b * ny..(b + 1) * ny;
                    let lfeat = if fts.is_empty() {
                        &mut [][..]
                    } else {
                        &mut self.block_feat[line.clone()]
                    };
                    let lside = ss.map(|_| &self.block_side[line.clone()]);
                    // A line left as it was is written back as it was.
                    self.scratch.run(&mut self.block_f[line], lfeat, lside);
                }
                scatter_columns(&self.block_f, nx, columns.clone(), fs);
                if !fts.is_empty() {
                    scatter_columns(&self.block_feat, nx, columns, fts);
                }
            }
        }
    }
}

/// Columns the y pass moves at a time: 16 f32 are a 64-byte cache line of a row.
const COLUMN_BLOCK: usize = 16;

/// Columns `columns` of a slab `nx` wide into `block`, column after column (column
/// `i0 + b` at `b · ny..`), reading the slab row by row.
fn gather_columns<T: Copy>(
    slab: &[T],
    nx: usize,
    columns: std::ops::Range<usize>,
    block: &mut [T],
) {
    let ny = slab.len() / nx;
    for (j, row) in slab.chunks_exact(nx).enumerate() {
        for (b, &v) in row[columns.clone()].iter().enumerate() {
            block[b * ny + j] = v;
        }
    }
}

/// [`gather_columns`] the other way: the block's columns back into the slab.
fn scatter_columns<T: Copy>(
    block: &[T],
    nx: usize,
    columns: std::ops::Range<usize>,
    slab: &mut [T],
) {
    let ny = slab.len() / nx;
    for (j, row) in slab.chunks_exact_mut(nx).enumerate() {
        for (b, v) in row[columns.clone()].iter_mut().enumerate() {
            *v = block[b * ny + j];
        }
    }
}

/// Per-line buffers of the lower envelope, one entry per parabola (site) on it: its
/// position p, its height f(p) + p², its feature.
///
/// The arithmetic is in integers (squared cell distances are integers) and has no
/// division: where two parabolas cross is compared by cross-multiplying, exactly.
struct Scratch {
    site: Vec<i64>,
    height: Vec<i64>,
    feature: Vec<u32>,
}

impl Scratch {
    fn new(len: usize) -> Self {
        // A run's envelope has its cells and the two sites that bound it.
        let len = len + 2;
        Self {
            site: vec![0; len],
            height: vec![0; len],
            feature: vec![0; len],
        }
    }

    /// 1D squared distance transform of `f` in place; `feat` (if non-empty) follows. A
    /// line with no finite value (no site reaches it yet) or with every voxel a site is
    /// left as it was.
    ///
    /// A zero is a site on the line itself, and no parabola from beyond it gets below
    /// its own on this side: (q − p)² + f(p) ≥ (q − p)² > (q − z)² for q < z < p. So the
    /// line splits at its zeros into independent runs, each bounded by its zeros, and
    /// only the cells that are not sites cost envelope work. That is most of the work
    /// saved where sites are dense (the inside of the obstacles is the free space's
    /// transform) and nothing lost where they are sparse.
    ///
    /// With `sides` (for [`edt_to_other_side`]), the runs are the cells of one side and
    /// the voxels of the other side that bound them are the zeros.
    fn run(&mut self, f: &mut [f32], feat: &mut [u32], sides: Option<&[bool]>) {
        let with_feat = !feat.is_empty();
        let n = f.len();
        let mut q = 0;
        while q < n {
            let first = q;
            match sides {
                None => {
                    if f[q] == 0.0 {
                        q += 1;
                        continue;
                    }
                    while q < n && f[q] != 0.0 {
                        q += 1;
                    }
                }
                Some(sides) => {
                    let side = sides[q];
                    while q < n && sides[q] == side {
                        q += 1;
                    }
                }
            }
            // The run is first..q; the cells beside it (if any) are its bounding zeros.
            let feature_at = |i: usize| if with_feat { feat[i] } else { NO_SITE };
            let before = (first > 0).then(|| feature_at(first - 1));
            let after = (q < n).then(|| feature_at(q));
            let feat_run = if with_feat {
                &mut feat[first..q]
            } else {
                &mut [][..]
            };
            if with_feat {
                self.envelope::<true>(&mut f[first..q], feat_run, before, after);
            } else {
                self.envelope::<false>(&mut f[first..q], feat_run, before, after);
            }
        }
    }

    /// [`Scratch::run`] on one run of the line: the lower envelope of its parabolas and
    /// of the zero sites just before and after it (`Some(their feature)` where present),
    /// with the features where `FEAT`; left as it was without a parabola.
    fn envelope<const FEAT: bool>(
        &mut self,
        f: &mut [f32],
        feat: &mut [u32],
        before: Option<u32>,
        after: Option<u32>,
    ) {
        let len = f.len();
        let (site, height, feature) = (
            &mut self.site[..len + 2],
            &mut self.height[..len + 2],
            &mut self.feature[..len + 2],
        );
        // Lower envelope of the parabolas (x − p)² + f(p), left to right, the bounding
        // sites at −1 and len. Parabola b (right of a) is below a from
        // x_ab = (h_b − h_a) / 2(p_b − p_a) on; the top parabola k is hidden by a new one
        // n when x_kn ≤ x_jk (j below k), i.e. (h_n − h_k)(p_k − p_j) ≤ (h_k − h_j)(p_n − p_k).
        let mut count = 0usize;
        let mut add = |p: i64, fp: i64, id: u32| {
            let hp = fp + p * p;
            while count >= 2 {
                let (pk, hk) = (site[count - 1], height[count - 1]);
                let (pj, hj) = (site[count - 2], height[count - 2]);
                if (hp - hk) * (pk - pj) <= (hk - hj) * (p - pk) {
                    count -= 1;
                } else {
                    break;
                }
            }
            site[count] = p;
            height[count] = hp;
            if FEAT {
                feature[count] = id;
            }
            count += 1;
        };
        if let Some(id) = before {
            add(-1, 0, id);
        }
        for (q, &fq) in f.iter().enumerate() {
            if fq != FAR {
                add(q as i64, fq as i64, if FEAT { feat[q] } else { NO_SITE });
            }
        }
        if let Some(id) = after {
            add(len as i64, 0, id);
        }
        if count == 0 {
            return;
        }
        // Read the envelope left to right (parabola k + 1 takes over where
        // x_k,k+1 < q); everything it needs is in the buffers, so the run is overwritten
        // in place: (q − p)² + f(p) = q² − 2qp + h. Values stay below 2^24, exact in f32.
        let (site, height) = (&site[..count], &height[..count]);
        let mut k = 0usize;
        for (q, out) in f.iter_mut().enumerate() {
            let q = q as i64;
            while k + 1 < count && height[k + 1] - height[k] < 2 * q * (site[k + 1] - site[k]) {
                k += 1;
            }
            *out = (q * q - 2 * q * site[k] + height[k]) as f32;
            if FEAT {
                feat[q as usize] = feature[k];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(dims: [usize; 3], site: &[bool]) -> Vec<f32> {
        let [nx, ny, _] = dims;
        let coords = |i: usize| [i % nx, (i / nx) % ny, i / (nx * ny)];
        (0..site.len())
            .map(|i| {
                let a = coords(i);
                site.iter()
                    .enumerate()
                    .filter(|(_, s)| **s)
                    .map(|(j, _)| {
                        let b = coords(j);
                        (0..3)
                            .map(|k| (a[k] as f32 - b[k] as f32).powi(2))
                            .sum::<f32>()
                    })
                    .fold(FAR, f32::min)
            })
            .collect()
    }

    /// Small deterministic generator for the randomised cases (SplitMix64).
    fn splitmix(s: &mut u64) -> u64 {
        *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn edt_on_a_grid_split_over_threads_matches_brute_force() {
        // Large enough for the slab split (≥ 2^15 voxels), sparse sites.
        let dims = [41usize, 37, 29];
        let [nx, ny, _] = dims;
        let n = dims.iter().product::<usize>();
        let mut rng = 0xD15C_u64;
        // Sparse sites, then dense ones (the free space, as for the inside transform:
        // everything but 40 random 5-voxel cubes).
        let mut sparse = vec![false; n];
        for _ in 0..60 {
            sparse[(splitmix(&mut rng) as usize) % n] = true;
        }
        check_against_sites(dims, &sparse);
        let mut dense = vec![true; n];
        for _ in 0..40 {
            let c = [nx, ny, dims[2]].map(|d| (splitmix(&mut rng) as usize) % d);
            for k in c[2].saturating_sub(2)..(c[2] + 3).min(dims[2]) {
                for j in c[1].saturating_sub(2)..(c[1] + 3).min(ny) {
                    for i in c[0].saturating_sub(2)..(c[0] + 3).min(nx) {
                        dense[(k * ny + j) * nx + i] = false;
                    }
                }
            }
        }
        check_against_sites(dims, &dense);
        // The two-sided transform on the threaded path: each side the transform of the
        // other (both checked against brute force above and below).
        let free: Vec<bool> = dense.iter().map(|s| !s).collect();
        check_against_sites(dims, &free);
        let (to_dense, to_free) = (edt(dims, &dense, false, 3), edt(dims, &free, false, 3));
        for (i, d) in edt_to_other_side(dims, &dense, 3).into_iter().enumerate() {
            let want = if dense[i] {
                to_free.sq_dist[i]
            } else {
                to_dense.sq_dist[i]
            };
            assert_eq!(d, want, "voxel {i}");
        }
    }

    fn check_against_sites(dims: [usize; 3], site: &[bool]) {
        let [nx, ny, _] = dims;
        let n = site.len();
        let coords = |i: usize| [i % nx, (i / nx) % ny, i / (nx * ny)];
        let sites: Vec<[usize; 3]> = (0..n).filter(|&i| site[i]).map(coords).collect();
        // Dense sites: the nearest is close, search cubes of growing radius r (a site in
        // shell r is at least r away) until the best so far beats the next shell.
        let shell_search = |a: [usize; 3]| -> f32 {
            let mut best = FAR;
            for r in 0..dims.into_iter().max().unwrap_or(0) as i64 {
                for dk in -r..=r {
                    for dj in -r..=r {
                        for di in -r..=r {
                            if di.abs().max(dj.abs()).max(dk.abs()) != r {
                                continue;
                            }
                            let b = [a[0] as i64 + di, a[1] as i64 + dj, a[2] as i64 + dk];
                            if (0..3).any(|k| b[k] < 0 || b[k] >= dims[k] as i64) {
                                continue;
                            }
                            if site[(b[2] as usize * ny + b[1] as usize) * nx + b[0] as usize] {
                                best = best.min((di * di + dj * dj + dk * dk) as f32);
                            }
                        }
                    }
                }
                if best <= ((r + 1) * (r + 1)) as f32 {
                    break;
                }
            }
            best
        };
        let dt = edt(dims, site, true, 3);
        let nearest = dt.nearest.expect("features");
        for i in 0..n {
            let a = coords(i);
            let sq = |b: &[usize; 3]| -> f32 {
                (0..3).map(|k| (a[k] as f32 - b[k] as f32).powi(2)).sum()
            };
            let want = if sites.len() * 4 > n {
                shell_search(a)
            } else {
                sites.iter().map(sq).fold(FAR, f32::min)
            };
            assert_eq!(dt.sq_dist[i], want, "voxel {i}");
            assert!(site[nearest[i] as usize]);
            assert_eq!(sq(&coords(nearest[i] as usize)), want, "voxel {i}");
        }
    }

    #[test]
    fn edt_matches_brute_force() {
        let mut rng = 0x5EED_u64;
        for case in 0..128 {
            let mut pick = |lo: usize, hi: usize| lo + (splitmix(&mut rng) as usize) % (hi - lo);
            let (nx, ny, nz) = (pick(1, 9), pick(1, 9), pick(1, 9));
            // Sparse and dense sites: dense lines split at their sites.
            let density = (splitmix(&mut rng) >> 11) as f64 / (1u64 << 53) as f64
                * if case % 2 == 0 { 0.4 } else { 0.95 };
            let seed = splitmix(&mut rng);
            let dims = [nx, ny, nz];
            let n = nx * ny * nz;
            let mut s = seed;
            let site: Vec<bool> = (0..n)
                .map(|_| {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((s >> 33) as f64 / (1u64 << 31) as f64) < density
                })
                .collect();
            let dt = edt(dims, &site, true, 1);
            let expect = brute(dims, &site);
            // The two-sided transform: outside the sites, the distance to them; on
            // them, the distance to the nearest non-site.
            let not_site: Vec<bool> = site.iter().map(|s| !s).collect();
            let to_free = brute(dims, &not_site);
            let two_sided = edt_to_other_side(dims, &site, 1);
            for i in 0..n {
                let want = if site[i] { to_free[i] } else { expect[i] };
                assert_eq!(two_sided[i], want, "case {case} voxel {i}: two-sided");
            }
            let nearest = dt.nearest.expect("features");
            for i in 0..n {
                assert_eq!(dt.sq_dist[i], expect[i], "case {case} voxel {i}");
                if expect[i].is_finite() {
                    let j = nearest[i] as usize;
                    assert!(site[j]);
                    let a = [i % nx, (i / nx) % ny, i / (nx * ny)];
                    let b = [j % nx, (j / nx) % ny, j / (nx * ny)];
                    let d: f32 = (0..3).map(|k| (a[k] as f32 - b[k] as f32).powi(2)).sum();
                    assert_eq!(d, expect[i], "case {case} voxel {i}");
                } else {
                    assert_eq!(nearest[i], NO_SITE, "case {case} voxel {i}");
                }
            }
        }
    }
}
