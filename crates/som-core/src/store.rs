//! Node storage: the weights node-major (what snapshots hold and what the API hands out) and, beside
//! them, a lane-blocked copy that the BMU scan reads eight nodes at a time.
//!
//! The blocked copy is a cache: it is built on the first scan (so a network read from a file needs no
//! extra step), kept in step with every write made through [`NodeStore`]'s methods, and dropped (then
//! rebuilt lazily) when nodes are removed. It is never serialized, and comparison ignores it.

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::kernel::Blocks;

/// Node-major weights, `stride` values a node, with the blocked copy of [`Blocks`].
#[derive(Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub(crate) struct NodeStore {
    rows: Vec<f64>,
    #[serde(skip)]
    blocks: OnceLock<Blocks>,
}

impl NodeStore {
    pub fn from_rows(rows: Vec<f64>) -> Self {
        Self {
            rows,
            blocks: OnceLock::new(),
        }
    }

    /// The blocked copy for nodes of `stride` values, built now if it is missing.
    #[inline]
    pub fn blocks(&self, stride: usize) -> &Blocks {
        let blocks = self
            .blocks
            .get_or_init(|| Blocks::build(&self.rows, stride));
        debug_assert_eq!(blocks.stride(), stride);
        debug_assert_eq!(blocks.len() * stride, self.rows.len());
        blocks
    }

    /// Changes node `j` in place through `f` and keeps the blocked copy in step.
    #[inline]
    pub fn update_row(&mut self, j: usize, stride: usize, f: impl FnOnce(&mut [f64])) {
        let row = &mut self.rows[j * stride..(j + 1) * stride];
        f(row);
        if let Some(blocks) = self.blocks.get_mut() {
            blocks.set_row(j, row);
        }
    }

    /// Appends a node whose value `i` is `value(&rows, i)` (the rows as they were before the push).
    pub fn push_row(&mut self, stride: usize, mut value: impl FnMut(&[f64], usize) -> f64) {
        let start = self.rows.len();
        self.rows.reserve(stride);
        for i in 0..stride {
            let v = value(&self.rows[..start], i);
            self.rows.push(v);
        }
        if let Some(blocks) = self.blocks.get_mut() {
            blocks.push_row(&self.rows[start..]);
        }
    }

    /// Keeps the nodes whose `remove` flag is false, in order.
    pub fn remove_nodes(&mut self, stride: usize, remove: &[bool]) {
        let old = std::mem::take(&mut self.rows);
        self.rows = old
            .chunks_exact(stride)
            .zip(remove)
            .filter(|(_, &gone)| !gone)
            .flat_map(|(row, _)| row.iter().copied())
            .collect();
        self.blocks = OnceLock::new();
    }
}

impl std::ops::Deref for NodeStore {
    type Target = [f64];

    #[inline]
    fn deref(&self) -> &[f64] {
        &self.rows
    }
}

impl PartialEq for NodeStore {
    fn eq(&self, other: &Self) -> bool {
        self.rows == other.rows
    }
}

impl std::fmt::Debug for NodeStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.rows.fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize, stride: usize) -> Vec<f64> {
        (0..n * stride)
            .map(|i| ((i * 7919) % 101) as f64 / 101.0)
            .collect()
    }

    /// The blocked copy after any sequence of writes equals one built from the rows afresh.
    #[test]
    fn the_blocked_copy_follows_every_write() {
        let stride = 11;
        let mut store = NodeStore::from_rows(rows(13, stride));
        let _ = store.blocks(stride);
        store.update_row(3, stride, |r| r.iter_mut().for_each(|v| *v += 0.5));
        store.update_row(12, stride, |r| r[0] = -1.0);
        for _ in 0..5 {
            store.push_row(stride, |rows, i| rows[i] * 2.0);
        }
        assert_eq!(
            store.blocks(stride),
            &Blocks::build(&store.rows, stride),
            "after updates and pushes"
        );
        let mut remove = vec![false; 18];
        remove[0] = true;
        remove[9] = true;
        store.remove_nodes(stride, &remove);
        assert_eq!(store.len(), 16 * stride);
        assert_eq!(store.blocks(stride), &Blocks::build(&store.rows, stride));
        store.update_row(15, stride, |r| r[stride - 1] = 9.0);
        assert_eq!(store.blocks(stride), &Blocks::build(&store.rows, stride));
    }

    #[test]
    fn serializes_as_the_plain_rows() {
        let store = NodeStore::from_rows(rows(3, 4));
        let _ = store.blocks(4);
        let bytes = rmp_serde::to_vec(&store).unwrap();
        assert_eq!(bytes, rmp_serde::to_vec(&store.rows).unwrap());
        let back: NodeStore = rmp_serde::from_slice(&bytes).unwrap();
        assert_eq!(back, store);
        assert_eq!(back.blocks(4), store.blocks(4));
    }
}
