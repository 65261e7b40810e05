//! The 3×3×3 neighbourhood of a voxel: the moves of the seed search as slots, their
//! constants, and the sums of the fields over the boxes they span.

/// Slots of the 3×3×3 neighbourhood, indexed by `local`; slot 13 is the centre.
pub const SLOTS: usize = 27;
pub const CENTRE: usize = local([0, 0, 0]);

/// Index of offset `s` in a 3×3×3 neighbourhood.
#[inline]
pub const fn local(s: [i32; 3]) -> usize {
    ((s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1)) as usize
}

/// Offset of neighbourhood slot `l`.
pub const fn offset(l: usize) -> [i32; 3] {
    [
        (l % 3) as i32 - 1,
        ((l / 3) % 3) as i32 - 1,
        (l / 9) as i32 - 1,
    ]
}

/// Per-slot constants of the move to that neighbour (in cells).
pub(super) struct MoveTable {
    /// Offset along x, y, z.
    pub(super) d: [[f32; SLOTS]; 3],
    /// Length |Δq|.
    pub(super) len: [f32; SLOTS],
    /// 1 / number of voxels the move spans (the box between source and target).
    pub(super) inv_spanned: [f32; SLOTS],
}

impl MoveTable {
    pub(super) fn new() -> Self {
        let mut t = MoveTable {
            d: [[0.0; SLOTS]; 3],
            len: [0.0; SLOTS],
            inv_spanned: [0.0; SLOTS],
        };
        for l in 0..SLOTS {
            let o = offset(l);
            let nonzero = o.iter().filter(|&&v| v != 0).count();
            for (d, &o) in t.d.iter_mut().zip(&o) {
                d[l] = o as f32;
            }
            t.len[l] = (nonzero as f32).sqrt();
            t.inv_spanned[l] = 1.0 / (1u32 << nonzero) as f32;
        }
        t
    }

    /// The move into slot `l` in metres.
    #[inline]
    pub(super) fn step(&self, l: usize, cell: f32) -> (f32, f32, f32) {
        (
            self.d[0][l] * cell,
            self.d[1][l] * cell,
            self.d[2][l] * cell,
        )
    }
}

/// Sums of the fields over every box between the centre slot and each slot: lines along
/// x, then planes, then boxes (54 four-lane additions instead of up to 124). A NaN
/// (blocked) voxel poisons every box that contains it.
#[inline]
pub(super) fn box_sums(block: &[[f32; 4]; SLOTS]) -> [[f32; 4]; SLOTS] {
    #[inline(always)]
    fn add(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
    }
    let mut lines = [[0f32; 4]; SLOTS];
    for yz in 0..9 {
        let c = block[3 * yz + 1];
        lines[3 * yz] = add(c, block[3 * yz]);
        lines[3 * yz + 1] = c;
        lines[3 * yz + 2] = add(c, block[3 * yz + 2]);
    }
    let mut planes = [[0f32; 4]; SLOTS];
    for z in 0..3 {
        for x in 0..3 {
            let c = lines[9 * z + 3 + x];
            planes[9 * z + x] = add(c, lines[9 * z + x]);
            planes[9 * z + 3 + x] = c;
            planes[9 * z + 6 + x] = add(c, lines[9 * z + 6 + x]);
        }
    }
    let mut boxes = [[0f32; 4]; SLOTS];
    for xy in 0..9 {
        let c = planes[9 + xy];
        boxes[xy] = add(c, planes[xy]);
        boxes[9 + xy] = c;
        boxes[18 + xy] = add(c, planes[18 + xy]);
    }
    boxes
}
