use serde::{Deserialize, Serialize};

use crate::Error;

/// Neighbour lists in compressed sparse row form.
///
/// The neighbours of query `i` are `indices[offsets[i]..offsets[i + 1]]`, sorted ascending,
/// each an index into the source point set (the same set for fluid-fluid lists, another
/// one such as boundary particles for fluid-boundary lists). Indices are `u32`: SPH sums
/// walk these arrays several times a step, and half-width indices halve that traffic.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct NeighborList {
    offsets: Vec<u32>,
    indices: Vec<u32>,
    /// Per-chunk row buffers that finders keep between fills, so refilling the list every
    /// step does not fault in fresh memory. Not part of the list's value.
    #[serde(skip)]
    scratch: Vec<Vec<u32>>,
}

impl PartialEq for NeighborList {
    fn eq(&self, other: &Self) -> bool {
        self.offsets == other.offsets && self.indices == other.indices
    }
}

impl Eq for NeighborList {}

impl NeighborList {
    /// An empty list (no queries), ready to be filled by a neighbour finder.
    pub fn new() -> Self {
        NeighborList {
            offsets: vec![0],
            indices: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Builds a list from raw CSR arrays, checking that `offsets` starts at 0, never
    /// decreases and ends at `indices.len()`, that every index is below `num_sources`, and
    /// that each row is strictly ascending.
    pub fn from_raw(
        offsets: Vec<u32>,
        indices: Vec<u32>,
        num_sources: usize,
    ) -> Result<Self, Error> {
        let bad = |reason: String| Err(Error::InvalidNeighborList { reason });
        if offsets.first() != Some(&0) {
            return bad("offsets must start with 0".into());
        }
        if *offsets.last().unwrap_or(&0) as usize != indices.len() {
            return bad(format!(
                "last offset {} differs from the {} indices",
                offsets.last().unwrap_or(&0),
                indices.len()
            ));
        }
        for (i, w) in offsets.windows(2).enumerate() {
            if w[0] > w[1] {
                return bad(format!("offsets decrease at row {i}"));
            }
            let row = &indices[w[0] as usize..w[1] as usize];
            if let Some(&j) = row.iter().find(|&&j| j as usize >= num_sources) {
                return bad(format!("row {i} names source {j} of {num_sources}"));
            }
            if row.windows(2).any(|p| p[0] >= p[1]) {
                return bad(format!("row {i} is not strictly ascending"));
            }
        }
        Ok(NeighborList {
            offsets,
            indices,
            scratch: Vec::new(),
        })
    }

    /// Mutable access to both arrays, for finders that refill the list in place and keep
    /// its allocations. The caller must restore the invariants of [`NeighborList::from_raw`].
    pub fn raw_parts_mut(&mut self) -> (&mut Vec<u32>, &mut Vec<u32>) {
        (&mut self.offsets, &mut self.indices)
    }

    /// Like [`NeighborList::raw_parts_mut`], with the list's scratch buffers: a finder that
    /// builds rows in parallel chunks keeps one buffer per chunk here between fills. The
    /// scratch is not part of the list's value (not compared, not serialised).
    pub fn raw_parts_with_scratch_mut(
        &mut self,
    ) -> (&mut Vec<u32>, &mut Vec<u32>, &mut Vec<Vec<u32>>) {
        (&mut self.offsets, &mut self.indices, &mut self.scratch)
    }

    /// The number of query points (rows).
    #[inline]
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether there are no rows.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbours of query `i`, ascending.
    #[inline(always)]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// The row offsets (`len() + 1` entries).
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// All neighbour indices, row after row.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// The total number of (query, neighbour) pairs.
    pub fn num_pairs(&self) -> usize {
        self.indices.len()
    }

    /// Writes the transpose into `out`: row `j` of `out` lists the rows of `self` that
    /// contain `j`, ascending, for `j < num_sources`. Turns "fluid near each wall particle"
    /// into "wall particles near each fluid particle" without a second search, so both
    /// lists hold exactly the same pairs. `out`'s storage is reused.
    pub fn transpose_into(&self, num_sources: usize, out: &mut NeighborList) {
        let (offsets, indices) = out.raw_parts_mut();
        offsets.clear();
        offsets.resize(num_sources + 1, 0);
        for &j in &self.indices {
            offsets[j as usize + 1] += 1;
        }
        for k in 0..num_sources {
            offsets[k + 1] += offsets[k];
        }
        indices.clear();
        indices.resize(self.indices.len(), 0);
        // Rows of `self` are visited in ascending order, so each transposed row fills in
        // ascending order too. offsets[j] serves as row j's cursor, ending at the start
        // of row j + 1; one shift restores the starts (no scratch allocation).
        for (i, row) in self.rows().enumerate() {
            for &j in row {
                let slot = &mut offsets[j as usize];
                indices[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
        for k in (1..=num_sources).rev() {
            offsets[k] = offsets[k - 1];
        }
        offsets[0] = 0;
    }

    /// Writes into `out` the lists of blocks of `N` consecutive queries: row `c` of `out`
    /// is the ascending union of rows `c N .. (c + 1) N` of `self` (the last block may be
    /// shorter), each source once. A pair loop that takes a block's queries as the lanes
    /// of a vector and its union row as the partners (the cluster pair lists of Páll &
    /// Hess 2013) sees each query's own partners in its own ascending order, with the
    /// others in between as entries to skip. `out`'s storage is reused.
    pub fn block_unions_into<const N: usize>(&self, out: &mut NeighborList) {
        let blocks = self.len().div_ceil(N);
        let (offsets, indices) = out.raw_parts_mut();
        offsets.clear();
        offsets.reserve(blocks + 1);
        offsets.push(0);
        indices.clear();
        for c in 0..blocks {
            self.append_block_union::<N>(c * N, indices);
            offsets.push(indices.len() as u32);
        }
    }

    /// Appends to `out` the ascending union of rows `first .. first + N` (those that
    /// exist): a merge of up to `N` ascending rows, taking the smallest head each time.
    pub fn append_block_union<const N: usize>(&self, first: usize, out: &mut Vec<u32>) {
        self.merge_block::<N>(first, |j| out.push(j));
    }

    /// The length of the union [`NeighborList::append_block_union`] appends.
    pub fn block_union_len<const N: usize>(&self, first: usize) -> usize {
        let mut length = 0;
        self.merge_block::<N>(first, |_| length += 1);
        length
    }

    /// Writes the union [`NeighborList::append_block_union`] appends into `out`, which
    /// must be [`NeighborList::block_union_len`] long.
    ///
    /// # Panics
    ///
    /// If `out` is shorter than the union.
    pub fn write_block_union<const N: usize>(&self, first: usize, out: &mut [u32]) {
        let mut slots = out.iter_mut();
        self.merge_block::<N>(first, |j| {
            *slots.next().expect("out holds the union") = j;
        });
    }

    /// Calls `emit` with the ascending union of rows `first .. first + N`.
    #[inline]
    fn merge_block<const N: usize>(&self, first: usize, mut emit: impl FnMut(u32)) {
        let mut head = [0usize; N];
        let mut end = [0usize; N];
        for l in 0..N {
            if first + l < self.len() {
                head[l] = self.offsets[first + l] as usize;
                end[l] = self.offsets[first + l + 1] as usize;
            }
        }
        loop {
            let mut next = None::<u32>;
            for l in 0..N {
                if head[l] < end[l] {
                    let j = self.indices[head[l]];
                    next = Some(next.map_or(j, |m: u32| m.min(j)));
                }
            }
            let Some(j) = next else { break };
            emit(j);
            for l in 0..N {
                if head[l] < end[l] && self.indices[head[l]] == j {
                    head[l] += 1;
                }
            }
        }
    }

    /// Iterates over the rows.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[u32]> + '_ {
        self.offsets
            .windows(2)
            .map(|w| &self.indices[w[0] as usize..w[1] as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpose_lists_the_rows_containing_each_source() {
        let l = NeighborList::from_raw(vec![0, 2, 2, 5], vec![0, 3, 1, 3, 4], 5).unwrap();
        let mut t = NeighborList::new();
        l.transpose_into(5, &mut t);
        let expected = NeighborList::from_raw(vec![0, 1, 2, 2, 4, 5], vec![0, 2, 0, 2, 2], 3);
        assert_eq!(t, expected.unwrap());
        let mut back = NeighborList::new();
        t.transpose_into(3, &mut back);
        assert_eq!(back, l);
    }

    #[test]
    fn block_unions_merge_consecutive_rows() {
        let l = NeighborList::from_raw(vec![0, 3, 5, 5, 8, 9], vec![0, 2, 7, 2, 9, 1, 7, 8, 3], 10)
            .unwrap();
        let mut u = NeighborList::new();
        l.block_unions_into::<2>(&mut u);
        let expected =
            NeighborList::from_raw(vec![0, 4, 7, 8], vec![0, 2, 7, 9, 1, 7, 8, 3], 10).unwrap();
        assert_eq!(u, expected);
        l.block_unions_into::<8>(&mut u);
        let all = NeighborList::from_raw(vec![0, 7], vec![0, 1, 2, 3, 7, 8, 9], 10).unwrap();
        assert_eq!(u, all);
        NeighborList::new().block_unions_into::<8>(&mut u);
        assert_eq!(u, NeighborList::new());
        assert_eq!(l.block_union_len::<2>(2), 3);
        let mut out = [0; 3];
        l.write_block_union::<2>(2, &mut out);
        assert_eq!(out, [1, 7, 8]);
    }

    #[test]
    fn rows_are_read_back() {
        let l = NeighborList::from_raw(vec![0, 2, 2, 3], vec![0, 4, 1], 5).unwrap();
        assert_eq!(l.len(), 3);
        assert_eq!(l.neighbors(0), &[0, 4]);
        assert!(l.neighbors(1).is_empty());
        assert_eq!(
            l.rows().map(<[u32]>::len).collect::<Vec<_>>(),
            vec![2, 0, 1]
        );
        assert_eq!(l.num_pairs(), 3);
    }

    #[test]
    fn malformed_arrays_are_errors() {
        for (offsets, indices) in [
            (vec![1, 2], vec![0, 1]),
            (vec![0, 3], vec![0, 1]),
            (vec![0, 2, 1], vec![0, 1]),
            (vec![0, 2], vec![1, 0]),
            (vec![0, 2], vec![1, 1]),
            (vec![0, 1], vec![9]),
        ] {
            assert!(
                NeighborList::from_raw(offsets.clone(), indices.clone(), 5).is_err(),
                "accepted {offsets:?} {indices:?}"
            );
        }
    }
}
