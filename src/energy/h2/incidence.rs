//! Vertex → (face, corner) incidence of one connectivity, as a CSR: the fixed order in which
//! per-face values are gathered into vertices. Each vertex sums its own slots, so the gather
//! needs no atomics and its result does not depend on how vertices are split among threads.

use crate::mesh::geometry::FaceIndex;

/// For every vertex `v` and corner `c`, the faces whose corner `c` is `v`, in face order;
/// gathered corner after corner, this is the order in which the tape's `scatter_add_rows` over
/// the stacked corner arrays adds them, so both sum in the same order.
#[derive(Clone, Debug)]
pub(super) struct Incidence {
    /// `faces[offsets[3v + c]..offsets[3v + c + 1]]` have corner `c` at vertex `v`.
    offsets: Vec<usize>,
    faces: Vec<u32>,
}

impl Incidence {
    pub fn new(index: &FaceIndex) -> Self {
        let n = index.n_vertices();
        let corners = [0, 1, 2].map(|c| index.corner(c));
        let mut offsets = vec![0usize; 3 * n + 1];
        for (c, corner) in corners.iter().enumerate() {
            for &v in corner.iter() {
                offsets[3 * v as usize + c + 1] += 1;
            }
        }
        for s in 0..3 * n {
            offsets[s + 1] += offsets[s];
        }
        let mut next = offsets.clone();
        let mut faces = vec![0u32; offsets[3 * n]];
        for (c, corner) in corners.iter().enumerate() {
            for (f, &v) in corner.iter().enumerate() {
                let slot = &mut next[3 * v as usize + c];
                faces[*slot] = u32::try_from(f).expect("fewer than 2³² faces");
                *slot += 1;
            }
        }
        Incidence { offsets, faces }
    }

    /// The faces whose corner `c` is vertex `v`, in order.
    #[inline(always)]
    pub fn at(&self, v: usize, c: usize) -> impl Iterator<Item = usize> + '_ {
        self.faces[self.offsets[3 * v + c]..self.offsets[3 * v + c + 1]]
            .iter()
            .map(|&f| f as usize)
    }
}
