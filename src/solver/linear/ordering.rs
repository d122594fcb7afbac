//! The home-grown fill-reducing ordering: a graph nested dissection for
//! the large patterns of the hybrid tangent (its coupling reaches two rings
//! of nodes), leaves ordered by faer's AMD — and its separator tree, by
//! which the ordering of a locally changed pattern (a remodelled topology
//! over the same unknowns) is repaired instead of computed again.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;

/// Leaves of the dissection at most this many (compressed) vertices are
/// ordered by AMD.
const ND_LEAF: usize = 256;

/// A nested-dissection ordering of the symmetric pattern whose lower
/// triangle is `pattern`: `(fwd, inv)` with `fwd[new] = old`.
///
/// Columns with identical neighbourhoods next to each other (the `x` and
/// `y` DOFs of a node) are merged into one vertex first. Each piece is split
/// by a level set of a breadth-first search from a pseudo-peripheral vertex
/// (the level where the count passes half: a vertex separator whatever the
/// coupling's reach); the two sides are ordered recursively, then the
/// separator. Disconnected pieces are ordered one by one; pieces of at most
/// `ND_LEAF` vertices by faer's AMD on their own subgraph.
pub fn nested_dissection(pattern: SymbolicSparseColMatRef<'_, usize>) -> (Vec<usize>, Vec<usize>) {
    let (fwd, inv, _) = nested_dissection_tree(pattern);
    (fwd, inv)
}

/// [`nested_dissection`] with the tree of pieces it ordered.
pub fn nested_dissection_tree(
    pattern: SymbolicSparseColMatRef<'_, usize>,
) -> (Vec<usize>, Vec<usize>, SeparatorTree) {
    let n = pattern.ncols();
    // full adjacency (both triangles, no diagonal)
    let mut deg = vec![0usize; n];
    for c in 0..n {
        for r in pattern.row_idx_of_col(c) {
            if r != c {
                deg[r] += 1;
                deg[c] += 1;
            }
        }
    }
    let mut ptr = vec![0usize; n + 1];
    for i in 0..n {
        ptr[i + 1] = ptr[i] + deg[i];
    }
    let mut adj = vec![0usize; ptr[n]];
    let mut fill = ptr[..n].to_vec();
    for c in 0..n {
        for r in pattern.row_idx_of_col(c) {
            if r != c {
                adj[fill[r]] = c;
                fill[r] += 1;
                adj[fill[c]] = r;
                fill[c] += 1;
            }
        }
    }
    for i in 0..n {
        adj[ptr[i]..ptr[i + 1]].sort_unstable();
    }
    // supervariables: runs of consecutive columns with equal closed
    // neighbourhoods
    let closed_eq = |a: usize, b: usize| {
        let (na, nb) = (&adj[ptr[a]..ptr[a + 1]], &adj[ptr[b]..ptr[b + 1]]);
        na.len() == nb.len()
            && na.binary_search(&b).is_ok()
            && na
                .iter()
                .filter(|&&x| x != b)
                .zip(nb.iter().filter(|&&x| x != a))
                .all(|(x, y)| x == y)
    };
    let mut group = vec![0usize; n];
    let mut members: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        if i > 0 && closed_eq(i - 1, i) {
            group[i] = group[i - 1];
            members[group[i]].push(i);
        } else {
            group[i] = members.len();
            members.push(vec![i]);
        }
    }
    let m = members.len();
    let mut gptr = vec![0usize; m + 1];
    let mut gadj = Vec::new();
    for (g, mem) in members.iter().enumerate() {
        let i = mem[0];
        let mut nb: Vec<usize> = adj[ptr[i]..ptr[i + 1]]
            .iter()
            .map(|&j| group[j])
            .filter(|&h| h != g)
            .collect();
        nb.sort_unstable();
        nb.dedup();
        gadj.extend(nb);
        gptr[g + 1] = gadj.len();
    }
    drop(adj);
    let graph = Graph {
        ptr: gptr,
        adj: gadj,
    };
    let mut order = Vec::with_capacity(m);
    let mut state = Dissection {
        mark: vec![usize::MAX; m],
        level: vec![0; m],
        local: vec![usize::MAX; m],
        stamp: 0,
        piece_of: vec![0; m],
        parent: Vec::new(),
        rank: Vec::new(),
        emitted: 0,
    };
    let all: Vec<usize> = (0..m).collect();
    state.dissect(&graph, all, &mut order);
    let mut fwd = Vec::with_capacity(n);
    for g in order {
        fwd.extend_from_slice(&members[g]);
    }
    let inv = inverse(&fwd);
    let piece = group.iter().map(|&g| state.piece_of[g]).collect();
    let tree = SeparatorTree::new(piece, state.parent, state.rank);
    (fwd, inv, tree)
}

/// `inv[fwd[k]] = k`.
fn inverse(fwd: &[usize]) -> Vec<usize> {
    let mut inv = vec![0usize; fwd.len()];
    for (new, &old) in fwd.iter().enumerate() {
        inv[old] = new;
    }
    inv
}

/// The pieces of a nested dissection: each unknown belongs to a leaf (a
/// piece ordered by AMD) or to a separator, and each piece's unknowns are
/// ordered after those of the pieces below it. Two unknowns in pieces of
/// which neither is below the other are never coupled — the property that
/// keeps the factor sparse, and the one a remodelled pattern breaks where
/// a new bar crosses a separator.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "simulator", derive(serde::Serialize, serde::Deserialize))]
pub struct SeparatorTree {
    /// The piece of each unknown.
    piece: Vec<u32>,
    /// Each piece's parent (`u32::MAX`: the root).
    parent: Vec<u32>,
    /// Each piece's place in the ordering (a post-order of the tree).
    rank: Vec<u32>,
}

impl SeparatorTree {
    fn new(piece: Vec<u32>, parent: Vec<u32>, rank: Vec<u32>) -> Self {
        Self {
            piece,
            parent,
            rank,
        }
    }

    /// Depths from the parents (a parent comes before its children).
    fn depths(&self) -> Vec<u32> {
        let mut depth = vec![0u32; self.parent.len()];
        for (p, &q) in self.parent.iter().enumerate() {
            if q != u32::MAX {
                depth[p] = depth[q as usize] + 1;
            }
        }
        depth
    }

    /// Whether it is a tree over `n` unknowns (a saved one may not be):
    /// piece 0 its only root, every other piece's parent before it.
    fn fits(&self, n: usize) -> bool {
        let pieces = self.parent.len();
        self.piece.len() == n
            && self.rank.len() == pieces
            && self.parent.first() == Some(&u32::MAX)
            && self.piece.iter().all(|&p| (p as usize) < pieces)
            && self
                .parent
                .iter()
                .enumerate()
                .skip(1)
                .all(|(p, &q)| (q as usize) < p)
    }

    /// The lowest piece above (or at) both `a` and `b`.
    fn common_ancestor(&self, depth: &[u32], mut a: u32, mut b: u32) -> u32 {
        while depth[a as usize] > depth[b as usize] {
            a = self.parent[a as usize];
        }
        while depth[b as usize] > depth[a as usize] {
            b = self.parent[b as usize];
        }
        while a != b {
            a = self.parent[a as usize];
            b = self.parent[b as usize];
        }
        a
    }

    /// Couplings of `pattern` between two pieces of which neither is below
    /// the other.
    #[cfg(test)]
    pub(super) fn crossings(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> usize {
        let depth = self.depths();
        (0..pattern.ncols())
            .flat_map(|c| pattern.row_idx_of_col(c).map(move |r| (r, c)))
            .filter(|&(r, c)| {
                let (a, b) = (self.piece[r], self.piece[c]);
                let top = self.common_ancestor(&depth, a, b);
                top != a && top != b
            })
            .count()
    }

    /// The tree and ordering (`fwd`, `inv`, moves made) for `pattern`,
    /// a locally changed pattern over the same `n` unknowns (`None`:
    /// another size). Every coupling between two pieces of which neither is
    /// below the other moves its row's unknown up into the separator of
    /// their lowest common piece, where it is coupled only to pieces above
    /// and below it — a move that keeps every other coupling so, so one
    /// pass suffices. The ordering then follows the tree as before: pieces
    /// in their post-order, the unknowns of a piece in their old order
    /// (`inv`), those moved into a separator first.
    pub fn repaired(
        &self,
        pattern: SymbolicSparseColMatRef<'_, usize>,
        inv: &[usize],
    ) -> Option<(SeparatorTree, Vec<usize>, Vec<usize>, usize)> {
        let n = pattern.ncols();
        if !self.fits(n) || inv.len() != n {
            return None;
        }
        let depth = self.depths();
        let mut piece = self.piece.clone();
        let mut moved = 0;
        for c in 0..n {
            for r in pattern.row_idx_of_col(c) {
                let (a, b) = (piece[r], piece[c]);
                if a == b {
                    continue;
                }
                let top = self.common_ancestor(&depth, a, b);
                if top != a && top != b {
                    piece[r] = top;
                    moved += 1;
                }
            }
        }
        let mut fwd: Vec<usize> = (0..n).collect();
        fwd.sort_unstable_by_key(|&k| (self.rank[piece[k] as usize], inv[k]));
        let inv = inverse(&fwd);
        let tree = Self::new(piece, self.parent.clone(), self.rank.clone());
        Some((tree, fwd, inv, moved))
    }
}

struct Graph {
    ptr: Vec<usize>,
    adj: Vec<usize>,
}

impl Graph {
    fn neighbours(&self, v: usize) -> &[usize] {
        &self.adj[self.ptr[v]..self.ptr[v + 1]]
    }
}

struct Dissection {
    /// `mark[v] == stamp`: `v` belongs to the piece being processed.
    mark: Vec<usize>,
    level: Vec<usize>,
    local: Vec<usize>,
    stamp: usize,
    /// The piece each vertex was ordered in ([`SeparatorTree`]).
    piece_of: Vec<u32>,
    /// Each piece's parent.
    parent: Vec<u32>,
    /// Each piece's place in the ordering (`u32::MAX` until emitted).
    rank: Vec<u32>,
    /// Pieces emitted so far.
    emitted: u32,
}

impl Dissection {
    /// Breadth-first search inside the marked piece from `start`: the
    /// vertices reached, in order, with their level in `self.level`.
    fn bfs(&mut self, g: &Graph, start: usize, visit: usize) -> Vec<usize> {
        let mut queue = vec![start];
        self.mark[start] = visit;
        self.level[start] = 0;
        let mut head = 0;
        while head < queue.len() {
            let v = queue[head];
            head += 1;
            for &w in g.neighbours(v) {
                if self.mark[w] == visit - 1 {
                    self.mark[w] = visit;
                    self.level[w] = self.level[v] + 1;
                    queue.push(w);
                }
            }
        }
        queue
    }

    /// A new piece below `parent` (`u32::MAX`: the root).
    fn new_piece(&mut self, parent: u32) -> u32 {
        self.parent.push(parent);
        self.rank.push(u32::MAX);
        (self.parent.len() - 1) as u32
    }

    /// Records that piece `id`'s own vertices `own` come next.
    fn emit(&mut self, id: u32, own: &[usize]) {
        for &v in own {
            self.piece_of[v] = id;
        }
        self.rank[id as usize] = self.emitted;
        self.emitted += 1;
    }

    /// Appends an ordering of `piece` to `order` (explicit stack, no
    /// recursion depth limit), recording its tree of pieces.
    fn dissect(&mut self, g: &Graph, piece: Vec<usize>, order: &mut Vec<usize>) {
        // Work items: a piece to split, or a piece's own vertices (its
        // separator) to emit after the pieces pushed above it.
        enum Item {
            Piece(u32, Vec<usize>),
            Emit(u32, Vec<usize>),
        }
        let root = self.new_piece(u32::MAX);
        let mut stack = vec![Item::Piece(root, piece)];
        while let Some(item) = stack.pop() {
            let (id, piece) = match item {
                Item::Emit(id, sep) => {
                    self.emit(id, &sep);
                    order.extend(sep);
                    continue;
                }
                Item::Piece(id, p) => (id, p),
            };
            if piece.len() <= ND_LEAF {
                self.leaf(g, id, &piece, order);
                continue;
            }
            // mark the piece: stamp (members), BFS visits use stamp+1, +2
            self.stamp += 3;
            let s = self.stamp;
            for &v in &piece {
                self.mark[v] = s;
            }
            // connected component of piece[0], pseudo-peripheral start
            let comp = self.bfs(g, piece[0], s + 1);
            if comp.len() < piece.len() {
                // several components: order each by itself
                let rest: Vec<usize> = piece
                    .iter()
                    .copied()
                    .filter(|&v| self.mark[v] == s)
                    .collect();
                let (r, c) = (self.new_piece(id), self.new_piece(id));
                stack.push(Item::Emit(id, Vec::new()));
                stack.push(Item::Piece(r, rest));
                stack.push(Item::Piece(c, comp));
                continue;
            }
            let far = *comp.last().unwrap_or(&piece[0]);
            // second search from the far end (a pseudo-peripheral vertex)
            self.stamp += 3;
            let s = self.stamp;
            for &v in &piece {
                self.mark[v] = s;
            }
            let levels = self.bfs(g, far, s + 1);
            let depth = levels.last().map_or(0, |&v| self.level[v]);
            if depth < 2 {
                self.leaf(g, id, &piece, order);
                continue;
            }
            // the level where the count passes half, kept off the ends
            let mut count = vec![0usize; depth + 1];
            for &v in &levels {
                count[self.level[v]] += 1;
            }
            let half = levels.len() / 2;
            let (mut acc, mut cut) = (0, 1);
            for (l, &c) in count.iter().enumerate() {
                acc += c;
                if acc >= half {
                    cut = l.clamp(1, depth - 1);
                    break;
                }
            }
            // among the levels near the middle, the smallest one
            let lo = cut.saturating_sub(2).max(1);
            let hi = (cut + 2).min(depth - 1);
            let mut best = cut;
            let mut acc_lo: usize = count[..lo].iter().sum();
            for l in lo..=hi {
                let below = acc_lo;
                let above = levels.len() - below - count[l];
                if count[l] < count[best] && below.min(above) * 3 >= levels.len() / 2 {
                    best = l;
                }
                acc_lo += count[l];
            }
            let (mut a, mut b, mut sep) = (Vec::new(), Vec::new(), Vec::new());
            for &v in &levels {
                match self.level[v].cmp(&best) {
                    std::cmp::Ordering::Less => a.push(v),
                    std::cmp::Ordering::Greater => b.push(v),
                    std::cmp::Ordering::Equal => sep.push(v),
                }
            }
            let (ia, ib) = (self.new_piece(id), self.new_piece(id));
            stack.push(Item::Emit(id, sep));
            stack.push(Item::Piece(ib, b));
            stack.push(Item::Piece(ia, a));
        }
    }

    /// A leaf of the tree: `piece` ordered by AMD.
    fn leaf(&mut self, g: &Graph, id: u32, piece: &[usize], order: &mut Vec<usize>) {
        self.emit(id, piece);
        self.amd_leaf(g, piece, order);
    }

    /// Orders a small piece by AMD on its induced subgraph.
    fn amd_leaf(&mut self, g: &Graph, piece: &[usize], order: &mut Vec<usize>) {
        let k = piece.len();
        if k <= 2 {
            order.extend_from_slice(piece);
            return;
        }
        for (i, &v) in piece.iter().enumerate() {
            self.local[v] = i;
        }
        let mut col_ptr = vec![0usize; k + 1];
        let mut row_idx = Vec::new();
        for (i, &v) in piece.iter().enumerate() {
            let mut rows: Vec<usize> = g
                .neighbours(v)
                .iter()
                .filter_map(|&w| {
                    let j = self.local[w];
                    (j != usize::MAX && j > i && piece.get(j) == Some(&w)).then_some(j)
                })
                .collect();
            rows.push(i);
            rows.sort_unstable();
            row_idx.extend(rows);
            col_ptr[i + 1] = row_idx.len();
        }
        let nnz = row_idx.len();
        let mat = SymbolicSparseColMatRef::new_checked(k, k, &col_ptr, None, &row_idx);
        let (mut fwd, mut inv) = (vec![0usize; k], vec![0usize; k]);
        let mut buffer = MemBuffer::new(amd::order_scratch::<usize>(k, nnz));
        let ok = amd::order(
            &mut fwd,
            &mut inv,
            mat,
            amd::Control::default(),
            MemStack::new(&mut buffer),
        )
        .is_ok();
        for &v in piece {
            self.local[v] = usize::MAX;
        }
        if ok {
            order.extend(fwd.iter().map(|&i| piece[i]));
        } else {
            order.extend_from_slice(piece);
        }
    }
}
