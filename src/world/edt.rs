//! Exact Euclidean distance transforms on voxel grids: Felzenszwalb & Huttenlocher's
//! linear-time lower envelope of parabolas, applied separably along x, y and z.
//!
//! The transform also carries, for every voxel, the flat index of its nearest site (the
//! *feature transform*), which the hazard field uses to read the risk r(q) of the nearest
//! hazard. Distances are between voxel centres, in cells; callers scale by the cell size.
//! The z pass sweeps whole slabs; the x and y passes of each xy slab run on one core.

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
/// inside one slab, so the slabs are split over the cores and transformed in place.
pub fn edt(dims: [usize; 3], site: &[bool], features: bool) -> DistanceTransform {
    transform(dims, site, false, features)
}

/// [`edt`] with the sites where `not_site` is false (the distance inside a region to its
/// outside), without building the complement.
pub fn edt_of_complement(dims: [usize; 3], not_site: &[bool]) -> DistanceTransform {
    transform(dims, not_site, true, false)
}

/// Sites where `mask[i] != invert`.
fn transform(dims: [usize; 3], mask: &[bool], invert: bool, features: bool) -> DistanceTransform {
    let [nx, ny, nz] = dims;
    let n = nx * ny * nz;
    assert_eq!(mask.len(), n, "site mask must match the grid");
    let mut f = vec![FAR; n];
    let mut feat: Option<Vec<u32>> = features.then(|| vec![NO_SITE; n]);
    if n > 0 {
        column_pass(dims, mask, invert, &mut f, feat.as_deref_mut());
        slab_passes(dims, &mut f, feat.as_deref_mut());
    }
    DistanceTransform {
        sq_dist: f,
        nearest: feat,
    }
}

/// Pass z on the binary sites, forward then backward: the squared distance to the
/// nearest site above or below in each column (and that site), sweeping whole xy slabs.
fn column_pass(
    dims: [usize; 3],
    site: &[bool],
    invert: bool,
    f: &mut [f32],
    mut feat: Option<&mut [u32]>,
) {
    let [nx, ny, nz] = dims;
    let slab = nx * ny;
    // Pass z, forward then backward: the nearest site above and below in each column.
    let mut last = vec![u32::MAX; slab];
    for k in 0..nz {
        let row = k * slab..(k + 1) * slab;
        for (c, (&s, out)) in site[row.clone()]
            .iter()
            .zip(&mut f[row.clone()])
            .enumerate()
        {
            if s != invert {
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
            if site[i] != invert {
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

/// Passes x and y, slab by slab, in place; the slabs are split over the cores.
fn slab_passes(dims: [usize; 3], f: &mut [f32], feat: Option<&mut [u32]>) {
    let [nx, ny, nz] = dims;
    let n = nx * ny * nz;
    let slab = nx * ny;
    // Passes x and y, slab by slab, the slabs split over the cores.
    let threads = if n < 1 << 15 {
        1
    } else {
        std::thread::available_parallelism()
            .map_or(1, |t| t.get())
            .clamp(1, 8)
    };
    let per = nz.div_ceil(threads).max(1) * slab;
    let transform = |f: &mut [f32], ft: &mut [u32]| {
        let mut scratch = Scratch::new(nx.max(ny));
        let (mut lf, mut lfeat) = (Vec::with_capacity(ny), Vec::with_capacity(ny));
        for (k, fs) in f.chunks_mut(slab).enumerate() {
            let fts = if ft.is_empty() {
                &mut [][..]
            } else {
                &mut ft[k * slab..(k + 1) * slab]
            };
            for j in 0..ny {
                let row = j * nx..(j + 1) * nx;
                let fr = if fts.is_empty() {
                    &mut [][..]
                } else {
                    &mut fts[row.clone()]
                };
                scratch.run(&mut fs[row], fr);
            }
            for i in 0..nx {
                lf.clear();
                lf.extend((0..ny).map(|j| fs[j * nx + i]));
                lfeat.clear();
                if !fts.is_empty() {
                    lfeat.extend((0..ny).map(|j| fts[j * nx + i]));
                }
                if scratch.run(&mut lf, &mut lfeat) {
                    for (j, &v) in lf.iter().enumerate() {
                        fs[j * nx + i] = v;
                    }
                    for (j, &v) in lfeat.iter().enumerate() {
                        fts[j * nx + i] = v;
                    }
                }
            }
        }
    };
    let mut no_feat: Vec<u32> = Vec::new();
    std::thread::scope(|s| {
        let feat_chunks: Vec<&mut [u32]> = match feat {
            Some(ft) => ft.chunks_mut(per).collect(),
            None => Vec::new(),
        };
        let mut feat_chunks = feat_chunks.into_iter();
        let mut jobs = f.chunks_mut(per).peekable();
        while let Some(fc) = jobs.next() {
            let fc_feat = feat_chunks.next();
            let transform = &transform;
            if jobs.peek().is_none() {
                // The last chunk runs on this thread.
                transform(fc, fc_feat.unwrap_or(&mut no_feat[..]));
            } else {
                s.spawn(move || transform(fc, fc_feat.unwrap_or(&mut [][..])));
            }
        }
    });
}

/// Per-line buffers of the lower envelope, one entry per parabola (site) on it: its
/// position, its value f(p), f(p) + p², where it starts to be the lowest, its feature.
struct Scratch {
    site: Vec<f32>,
    value: Vec<f32>,
    height: Vec<f32>,
    from: Vec<f32>,
    feature: Vec<u32>,
}

impl Scratch {
    fn new(len: usize) -> Self {
        Self {
            site: vec![0.0; len],
            value: vec![0.0; len],
            height: vec![0.0; len],
            from: vec![0.0; len],
            feature: vec![0; len],
        }
    }

    /// 1D squared distance transform of `f` in place; `feat` (if non-empty) follows.
    /// Returns false when the line is left as it was: no finite value (no site reaches
    /// it yet), or all zero (every voxel is a site).
    ///
    /// A zero is a site on the line itself, and no parabola from beyond it gets below
    /// its own on this side: (q − p)² + f(p) ≥ (q − p)² > (q − z)² for q < z < p. So the
    /// line splits at its zeros into independent runs, each bounded by its zeros, and
    /// only the cells that are not sites cost envelope work. That is most of the work
    /// saved where sites are dense (the inside of the obstacles is the free space's
    /// transform) and nothing lost where they are sparse.
    fn run(&mut self, f: &mut [f32], feat: &mut [u32]) -> bool {
        let with_feat = !feat.is_empty();
        let n = f.len();
        let mut changed = false;
        let mut previous_zero: Option<usize> = None;
        for q in 0..=n {
            if q < n && f[q] != 0.0 {
                continue;
            }
            let first_inner = previous_zero.map_or(0, |z| z + 1);
            if q > first_inner {
                let run = previous_zero.unwrap_or(0)..(q + 1).min(n);
                let feat_run = if with_feat {
                    &mut feat[run.clone()]
                } else {
                    &mut [][..]
                };
                changed |= self.envelope(&mut f[run], feat_run);
            }
            previous_zero = Some(q);
        }
        changed
    }

    /// [`Scratch::run`] on one run of the line: the lower envelope of all its parabolas.
    fn envelope(&mut self, f: &mut [f32], feat: &mut [u32]) -> bool {
        let with_feat = !feat.is_empty();
        // Lower envelope of the parabolas (x − p)² + f(p), left to right, in one scan
        // that also notices the lines with nothing to do. Values are integers below
        // 2^24 (squared cell distances), so the f32 arithmetic is exact.
        let mut count = 0usize;
        let mut all_zero = true;
        for (q, &fq) in f.iter().enumerate() {
            all_zero &= fq == 0.0;
            if fq == FAR {
                continue;
            }
            let qf = q as f32;
            let hq = fq + qf * qf;
            let mut s = f32::NEG_INFINITY;
            while count > 0 {
                let k = count - 1;
                // Where parabola q gets below parabola k.
                s = (hq - self.height[k]) / (2.0 * (qf - self.site[k]));
                if s <= self.from[k] {
                    count -= 1;
                    s = f32::NEG_INFINITY;
                } else {
                    break;
                }
            }
            self.site[count] = qf;
            self.value[count] = fq;
            self.height[count] = hq;
            self.from[count] = s;
            if with_feat {
                self.feature[count] = feat[q];
            }
            count += 1;
        }
        if count == 0 || all_zero {
            return false;
        }
        // Read the envelope left to right; everything it needs is in the buffers, so the
        // line is overwritten in place.
        let mut k = 0usize;
        for (q, out) in f.iter_mut().enumerate() {
            let qf = q as f32;
            while k + 1 < count && self.from[k + 1] < qf {
                k += 1;
            }
            let dq = qf - self.site[k];
            *out = dq * dq + self.value[k];
            if with_feat {
                feat[q] = self.feature[k];
            }
        }
        true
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
        let dt = edt(dims, site, true);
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
            let dt = edt(dims, &site, true);
            let expect = brute(dims, &site);
            let not_site: Vec<bool> = site.iter().map(|s| !s).collect();
            assert_eq!(
                edt_of_complement(dims, &not_site).sq_dist,
                dt.sq_dist,
                "case {case}: the complement's transform"
            );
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
