//! Exact Euclidean distance transforms on voxel grids: Felzenszwalb & Huttenlocher's
//! linear-time lower envelope of parabolas, applied separably along x, y and z.
//!
//! The transform also carries, for every voxel, the flat index of its nearest site (the
//! *feature transform*), which the hazard field uses to read the risk r(q) of the nearest
//! hazard. Distances are between voxel centres, in cells; callers scale by the cell size.
//! Lines of each pass are independent and split over the available cores.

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
pub fn edt(dims: [usize; 3], site: &[bool], features: bool) -> DistanceTransform {
    let n = dims[0] * dims[1] * dims[2];
    assert_eq!(site.len(), n, "site mask must match the grid");
    let mut f: Vec<f32> = site.iter().map(|&s| if s { 0.0 } else { FAR }).collect();
    let mut feat: Option<Vec<u32>> = features.then(|| {
        site.iter()
            .enumerate()
            .map(|(i, &s)| if s { i as u32 } else { NO_SITE })
            .collect()
    });
    for axis in 0..3 {
        pass(dims, axis, &mut f, feat.as_deref_mut());
    }
    DistanceTransform {
        sq_dist: f,
        nearest: feat,
    }
}

/// One separable pass along `axis`, in place.
fn pass(dims: [usize; 3], axis: usize, f: &mut [f32], feat: Option<&mut [u32]>) {
    let len = dims[axis];
    let (stride, lines) = line_layout(dims, axis);
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 8);
    let chunk = lines.len().div_ceil(threads).max(1);
    // Each worker reads from a shared snapshot and returns its lines; simple and safe.
    let src_f: &[f32] = f;
    let src_feat: Option<&[u32]> = feat.as_deref();
    // Per worker: the starts of the lines it changed and their values, back to back.
    type Lines = (Vec<usize>, Vec<f32>, Vec<u32>);
    let results: Vec<Lines> = std::thread::scope(|s| {
        let handles: Vec<_> = lines
            .chunks(chunk)
            .map(|starts| {
                s.spawn(move || {
                    let mut scratch = Scratch::new(len);
                    let (mut done, mut all_f, mut all_feat) = (Vec::new(), Vec::new(), Vec::new());
                    let mut lf = vec![0f32; len];
                    let mut lfeat = Vec::new();
                    for &start in starts {
                        // A line without a site (free air far from everything) stays FAR.
                        let mut any = false;
                        for (t, x) in lf.iter_mut().enumerate() {
                            *x = src_f[start + t * stride];
                            any |= *x < FAR;
                        }
                        if !any {
                            continue;
                        }
                        lfeat.clear();
                        if let Some(ft) = src_feat {
                            lfeat.extend((0..len).map(|t| ft[start + t * stride]));
                        }
                        scratch.run(&mut lf, &mut lfeat);
                        done.push(start);
                        all_f.extend_from_slice(&lf);
                        all_feat.extend_from_slice(&lfeat);
                    }
                    (done, all_f, all_feat)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let mut feat = feat;
    for (starts, all_f, all_feat) in results {
        for (l, start) in starts.into_iter().enumerate() {
            let lf = &all_f[l * len..(l + 1) * len];
            for t in 0..len {
                f[start + t * stride] = lf[t];
            }
            if let Some(ft) = feat.as_deref_mut() {
                let lfeat = &all_feat[l * len..(l + 1) * len];
                for t in 0..len {
                    ft[start + t * stride] = lfeat[t];
                }
            }
        }
    }
}

/// The stride along `axis` and the start index of every line along it.
fn line_layout(dims: [usize; 3], axis: usize) -> (usize, Vec<usize>) {
    let [nx, ny, nz] = dims;
    let mut starts = Vec::new();
    match axis {
        0 => {
            for k in 0..nz {
                for j in 0..ny {
                    starts.push((k * ny + j) * nx);
                }
            }
            (1, starts)
        }
        1 => {
            for k in 0..nz {
                for i in 0..nx {
                    starts.push(k * ny * nx + i);
                }
            }
            (nx, starts)
        }
        _ => {
            for j in 0..ny {
                for i in 0..nx {
                    starts.push(j * nx + i);
                }
            }
            (nx * ny, starts)
        }
    }
}

struct Scratch {
    v: Vec<usize>,
    z: Vec<f32>,
    d: Vec<f32>,
    fo: Vec<u32>,
}

impl Scratch {
    fn new(len: usize) -> Self {
        Self {
            v: vec![0; len],
            z: vec![0.0; len + 1],
            d: vec![0.0; len],
            fo: vec![0; len],
        }
    }

    /// 1D squared distance transform of `f` in place; `feat` (if non-empty) follows.
    fn run(&mut self, f: &mut [f32], feat: &mut [u32]) {
        let n = f.len();
        let Some(first) = f.iter().position(|x| x.is_finite()) else {
            return; // no site on this line: everything stays FAR
        };
        let (v, z) = (&mut self.v, &mut self.z);
        let mut k = 0usize;
        v[0] = first;
        z[0] = f32::NEG_INFINITY;
        z[1] = f32::INFINITY;
        for q in first + 1..n {
            if !f[q].is_finite() {
                continue;
            }
            let fq = f[q] + (q * q) as f32;
            loop {
                let p = v[k];
                let s = (fq - (f[p] + (p * p) as f32)) / (2.0 * (q as f32 - p as f32));
                if s <= z[k] {
                    if k == 0 {
                        // Parabola q dominates everything to the left of the envelope start.
                        v[0] = q;
                        z[1] = f32::INFINITY;
                        break;
                    }
                    k -= 1;
                } else {
                    k += 1;
                    v[k] = q;
                    z[k] = s;
                    z[k + 1] = f32::INFINITY;
                    break;
                }
            }
        }
        let mut k = 0usize;
        let with_feat = !feat.is_empty();
        for q in 0..n {
            while z[k + 1] < q as f32 {
                k += 1;
            }
            let p = v[k];
            let dq = q as f32 - p as f32;
            self.d[q] = dq * dq + f[p];
            if with_feat {
                self.fo[q] = feat[p];
            }
        }
        f.copy_from_slice(&self.d[..n]);
        if with_feat {
            feat.copy_from_slice(&self.fo[..n]);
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
    fn edt_matches_brute_force() {
        let mut rng = 0x5EED_u64;
        for case in 0..64 {
            let mut pick = |lo: usize, hi: usize| lo + (splitmix(&mut rng) as usize) % (hi - lo);
            let (nx, ny, nz) = (pick(1, 9), pick(1, 9), pick(1, 9));
            let density = (splitmix(&mut rng) >> 11) as f64 / (1u64 << 53) as f64 * 0.4;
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
