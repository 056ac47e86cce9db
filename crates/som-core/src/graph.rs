//! The undirected edge set: one small sorted adjacency list per node, each entry (neighbour, age).
//!
//! Both endpoints store the edge with the same stored value, so ageing at a node touches both sides. No
//! self-loops, no duplicates; node ids are dense `0..len`. An edge's age is its stored value plus a graph-wide
//! offset, so that ageing every edge (the author's global ageing) is one increment instead of a pass over
//! every adjacency list.

use serde::{Deserialize, Serialize};

/// An undirected graph over dense node ids with an integer age per edge.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Graph {
    adjacency: Vec<Vec<(u32, u32)>>,
    /// Added to every stored value to give the age (wrapping arithmetic).
    #[serde(default)]
    offset: u32,
}

impl Graph {
    /// A graph with `nodes` isolated nodes.
    pub fn with_nodes(nodes: usize) -> Self {
        Self {
            adjacency: vec![Vec::new(); nodes],
            offset: 0,
        }
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.adjacency.len()
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.adjacency.iter().map(Vec::len).sum::<usize>() / 2
    }

    /// Appends an isolated node and returns its id.
    pub fn add_node(&mut self) -> usize {
        self.adjacency.push(Vec::new());
        self.adjacency.len() - 1
    }

    /// The neighbours of `node` with a stored value each (not the age: see [`Graph::age`]), sorted by
    /// neighbour id.
    pub fn neighbors(&self, node: usize) -> &[(u32, u32)] {
        &self.adjacency[node]
    }

    fn stored(&self, age: u32) -> u32 {
        age.wrapping_sub(self.offset)
    }

    fn effective(&self, stored: u32) -> u32 {
        stored.wrapping_add(self.offset)
    }

    /// Degree of `node`.
    pub fn degree(&self, node: usize) -> usize {
        self.adjacency[node].len()
    }

    /// The age of edge a-b, if present.
    pub fn age(&self, a: usize, b: usize) -> Option<u32> {
        let list = &self.adjacency[a];
        list.binary_search_by_key(&(b as u32), |e| e.0)
            .ok()
            .map(|i| self.effective(list[i].1))
    }

    fn set_half(&mut self, a: usize, b: usize, age: u32) {
        let list = &mut self.adjacency[a];
        match list.binary_search_by_key(&(b as u32), |e| e.0) {
            Ok(i) => list[i].1 = age,
            Err(i) => list.insert(i, (b as u32, age)),
        }
    }

    fn remove_half(&mut self, a: usize, b: usize) -> bool {
        let list = &mut self.adjacency[a];
        match list.binary_search_by_key(&(b as u32), |e| e.0) {
            Ok(i) => {
                list.remove(i);
                true
            }
            Err(_) => false,
        }
    }

    /// Creates edge a-b with `age`, or sets the age of the existing edge. Self-loops are ignored.
    pub fn connect(&mut self, a: usize, b: usize, age: u32) {
        if a == b {
            return;
        }
        let stored = self.stored(age);
        self.set_half(a, b, stored);
        self.set_half(b, a, stored);
    }

    /// Removes edge a-b; returns whether it existed.
    pub fn disconnect(&mut self, a: usize, b: usize) -> bool {
        let removed = self.remove_half(a, b);
        self.remove_half(b, a);
        removed
    }

    /// Ages every edge at `node` by one.
    pub fn age_edges_at(&mut self, node: usize) {
        let count = self.adjacency[node].len();
        for i in 0..count {
            let (other, age) = self.adjacency[node][i];
            let age = age.wrapping_add(1);
            self.adjacency[node][i].1 = age;
            let list = &mut self.adjacency[other as usize];
            if let Ok(k) = list.binary_search_by_key(&(node as u32), |e| e.0) {
                list[k].1 = age;
            }
        }
    }

    /// Ages every edge of the graph by one (one increment of the offset).
    pub fn age_all_edges(&mut self) {
        self.offset = self.offset.wrapping_add(1);
    }

    /// Removes the edges at `node` older than `max_age`; pushes the far endpoints of removed edges to
    /// `touched` and returns how many edges went.
    pub fn prune_edges_at(&mut self, node: usize, max_age: u32, touched: &mut Vec<usize>) -> usize {
        let mut removed = 0;
        let mut i = 0;
        while i < self.adjacency[node].len() {
            let (other, stored) = self.adjacency[node][i];
            if self.effective(stored) > max_age {
                self.adjacency[node].remove(i);
                self.remove_half(other as usize, node);
                touched.push(other as usize);
                removed += 1;
            } else {
                i += 1;
            }
        }
        if removed > 0 {
            touched.push(node);
        }
        removed
    }

    /// Removes every edge older than `max_age`; pushes both endpoints of removed edges to `touched`.
    pub fn prune_all_edges(&mut self, max_age: u32, touched: &mut Vec<usize>) -> usize {
        let mut removed = 0;
        let offset = self.offset;
        for (node, list) in self.adjacency.iter_mut().enumerate() {
            let before = list.len();
            list.retain(|&(other, stored)| {
                if stored.wrapping_add(offset) > max_age {
                    touched.push(other as usize);
                    false
                } else {
                    true
                }
            });
            if list.len() != before {
                touched.push(node);
                removed += before - list.len();
            }
        }
        removed / 2
    }

    /// Removes the nodes flagged in `remove`, compacting ids and keeping survivors' order: old id `i`
    /// becomes the number of survivors below `i`. Returns the map old -> new (None for removed).
    pub fn remove_nodes(&mut self, remove: &[bool]) -> Vec<Option<u32>> {
        let mut map = Vec::with_capacity(remove.len());
        let mut next = 0u32;
        for &gone in remove {
            if gone {
                map.push(None);
            } else {
                map.push(Some(next));
                next += 1;
            }
        }
        let old = std::mem::take(&mut self.adjacency);
        self.adjacency = old
            .into_iter()
            .zip(remove)
            .filter(|(_, &gone)| !gone)
            .map(|(list, _)| {
                list.into_iter()
                    .filter_map(|(other, age)| map[other as usize].map(|n| (n, age)))
                    .collect()
            })
            .collect();
        map
    }

    /// Which nodes to remove as isolated: those without edges among `candidates` (all nodes when None),
    /// keeping at least two nodes (a network needs a BMU and a second; the lowest ids stay). Returns the
    /// mask and how many are flagged.
    pub fn isolated_mask(&self, candidates: Option<&[usize]>) -> (Vec<bool>, usize) {
        let n = self.node_count();
        let mut remove = vec![false; n];
        let mut count = 0;
        let mut mark = |j: usize| {
            if !remove[j] && self.degree(j) == 0 {
                remove[j] = true;
                count += 1;
            }
        };
        match candidates {
            Some(c) => c.iter().for_each(|&j| mark(j)),
            None => (0..n).for_each(&mut mark),
        }
        if count > 0 && n - count < 2 {
            let mut keep = 2 - (n - count);
            for flag in remove.iter_mut() {
                if keep == 0 {
                    break;
                }
                if *flag {
                    *flag = false;
                    count -= 1;
                    keep -= 1;
                }
            }
        }
        (remove, count)
    }

    /// Every edge once, as (a, b, age) with a < b, in increasing order.
    pub fn edges(&self) -> Vec<(u32, u32, u32)> {
        let mut out = Vec::with_capacity(self.edge_count());
        for (a, list) in self.adjacency.iter().enumerate() {
            for &(b, stored) in list {
                if (a as u32) < b {
                    out.push((a as u32, b, self.effective(stored)));
                }
            }
        }
        out
    }

    /// Rebuilds a graph from an edge list; validates ids, self-loops, duplicates.
    pub fn from_edges(nodes: usize, edges: &[(u32, u32, u32)]) -> Result<Self, String> {
        let mut graph = Self::with_nodes(nodes);
        for &(a, b, age) in edges {
            if a as usize >= nodes || b as usize >= nodes {
                return Err(format!("edge {a}-{b} names a node outside 0..{nodes}"));
            }
            if a == b {
                return Err(format!("self-loop at node {a}"));
            }
            if graph.age(a as usize, b as usize).is_some() {
                return Err(format!("duplicate edge {a}-{b}"));
            }
            graph.connect(a as usize, b as usize, age);
        }
        Ok(graph)
    }

    /// Checks symmetry, sortedness, no self-loops and no duplicates (used by tests and on load).
    pub fn check(&self) -> Result<(), String> {
        for (a, list) in self.adjacency.iter().enumerate() {
            for w in list.windows(2) {
                if w[0].0 >= w[1].0 {
                    return Err(format!("adjacency of {a} not sorted or duplicated"));
                }
            }
            for &(b, stored) in list {
                let age = self.effective(stored);
                if b as usize == a {
                    return Err(format!("self-loop at {a}"));
                }
                if b as usize >= self.adjacency.len() {
                    return Err(format!("edge {a}-{b} out of range"));
                }
                if self.age(b as usize, a) != Some(age) {
                    return Err(format!("edge {a}-{b} not symmetric"));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connect_age_prune_and_compact() {
        let mut g = Graph::with_nodes(4);
        g.connect(0, 1, 0);
        g.connect(1, 2, 0);
        g.connect(2, 3, 5);
        g.connect(1, 1, 0);
        assert_eq!(g.edge_count(), 3);
        g.age_edges_at(1);
        assert_eq!(g.age(0, 1), Some(1));
        assert_eq!(g.age(2, 1), Some(1));
        let mut touched = Vec::new();
        assert_eq!(g.prune_all_edges(4, &mut touched), 1);
        assert!(g.check().is_ok());
        let map = g.remove_nodes(&[false, false, false, true]);
        assert_eq!(map, vec![Some(0), Some(1), Some(2), None]);
        assert_eq!(g.edges(), vec![(0, 1, 1), (1, 2, 1)]);
    }
}
