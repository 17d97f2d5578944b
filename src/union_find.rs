//! Union–find (disjoint sets) over `0..n`, shared by the renderer's fragment choice and the
//! cut's fracture classification. Each set's root is its smallest member, so the roots — and
//! everything built from them — do not depend on the order of the unions.

/// Disjoint sets over `0..n` with path halving; a set's root is its smallest index.
#[derive(Debug, Clone)]
pub struct UnionFind(Vec<u32>);

impl UnionFind {
    /// `n` singletons. Panics if `n` exceeds `u32::MAX` (the readers cap particle counts far
    /// below that).
    pub fn new(n: usize) -> UnionFind {
        assert!(
            n <= u32::MAX as usize,
            "union-find over more than 2^32 items"
        );
        UnionFind((0..n as u32).collect())
    }

    /// The root (smallest member) of `i`'s set.
    pub fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] as usize != i {
            let p = self.0[i] as usize;
            self.0[i] = self.0[p];
            i = self.0[i] as usize;
        }
        i
    }

    /// Joins the sets of `a` and `b`.
    pub fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.0[a.max(b)] = a.min(b) as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::UnionFind;

    #[test]
    fn roots_are_smallest_members_whatever_the_order() {
        let mut a = UnionFind::new(6);
        a.union(5, 3);
        a.union(3, 4);
        a.union(1, 2);
        let mut b = UnionFind::new(6);
        b.union(4, 3);
        b.union(2, 1);
        b.union(5, 4);
        for i in 0..6 {
            assert_eq!(a.find(i), b.find(i));
        }
        assert_eq!(a.find(5), 3);
        assert_eq!(a.find(2), 1);
        assert_eq!(a.find(0), 0);
    }
}
