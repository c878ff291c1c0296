//! Names available in expressions, and their slot layout.
//!
//! Parameter expressions (`[[scheduling.param]] expr`) may read, for an
//! `N`-joint chain (indices 1-based):
//!
//! | name | meaning | unit |
//! | --- | --- | --- |
//! | `q1`…`qN` | joint positions | rad |
//! | `qd1`…`qdN` | joint velocities | rad/s |
//! | `Mij` | mass matrix `M(q)` | kg·m² |
//! | `Minvij` | its inverse `M(q)⁻¹` | 1/(kg·m²) |
//! | `Bip` | the paper's Coriolis terms `B(q)` (Eq. 1), row `i`, column `p` = pair index of `(j, k)`, `j < k`, lexicographic: for N = 3, p = 1: (1,2), 2: (1,3), 3: (2,3) | kg·m² |
//! | `Cij` | the paper's centrifugal terms `C(q)` (Eq. 1), multiplying `q̇_j²` | kg·m² |
//! | `Gi` | gravity torque `G(q)` | N·m |
//! | `Corij` | Christoffel Coriolis matrix `C(q, q̇)`, `C(q,q̇) q̇ = n(q,q̇) − G(q)` | kg·m²/s |
//!
//! Two-index names may also be written with underscores, `M_1_2`, which is
//! required when an index has more than one digit (N ≥ 10, or `B` columns
//! past 9). `pi` is the constant π. Matrix-entry expressions (`scheduling.a`,
//! `scheduling.b`) read the parameters by name and the model entries above,
//! which must be constant over the state box; they may not read `q`/`qd`.

/// A block of model quantities a parameter expression may read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// Joint positions.
    Q,
    /// Joint velocities.
    Qd,
    /// Mass matrix.
    M,
    /// Inverse mass matrix.
    Minv,
    /// Paper's Coriolis terms B (N × N(N−1)/2).
    B,
    /// Paper's centrifugal terms C (N × N).
    C,
    /// Gravity torque G (N).
    G,
    /// Christoffel Coriolis matrix (N × N).
    Cor,
}

/// Slot layout of the variables of an `N`-joint chain: `q`, `qd`, `M`,
/// `Minv`, `B`, `C`, `G`, `Cor`, each row-major, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VarLayout {
    n: usize,
}

impl VarLayout {
    /// Layout for `n` joints.
    pub fn new(n: usize) -> Self {
        VarLayout { n }
    }

    /// Number of joints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of Coriolis pairs `N(N−1)/2`.
    pub fn n_pairs(&self) -> usize {
        self.n * self.n.saturating_sub(1) / 2
    }

    /// (rows, columns) of a block; vectors have one column.
    pub fn shape(&self, b: Block) -> (usize, usize) {
        let n = self.n;
        match b {
            Block::Q | Block::Qd | Block::G => (n, 1),
            Block::M | Block::Minv | Block::C | Block::Cor => (n, n),
            Block::B => (n, self.n_pairs()),
        }
    }

    const ORDER: [Block; 8] = [
        Block::Q,
        Block::Qd,
        Block::M,
        Block::Minv,
        Block::B,
        Block::C,
        Block::G,
        Block::Cor,
    ];

    /// First slot of a block.
    pub fn offset(&self, b: Block) -> usize {
        let mut off = 0;
        for x in Self::ORDER {
            if x == b {
                return off;
            }
            let (r, c) = self.shape(x);
            off += r * c;
        }
        off
    }

    /// Total number of slots.
    pub fn len(&self) -> usize {
        let (r, c) = self.shape(Block::Cor);
        self.offset(Block::Cor) + r * c
    }

    /// True for a chain with no joints.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The block a slot belongs to.
    pub fn block_of(&self, slot: usize) -> Option<Block> {
        Self::ORDER
            .into_iter()
            .rev()
            .find(|b| slot >= self.offset(*b))
            .filter(|_| slot < self.len())
    }

    /// The name of a slot as an expression would write it (`M12`, `qd1`, `B_1_10`).
    pub fn name_of(&self, slot: usize) -> String {
        let Some(b) = self.block_of(slot) else {
            return format!("slot{slot}");
        };
        let k = slot - self.offset(b);
        let (_, cols) = self.shape(b);
        let prefix = Self::prefix(b);
        if cols == 1 && !matches!(b, Block::B) {
            format!("{prefix}{}", k + 1)
        } else {
            let (i, j) = (k / cols + 1, k % cols + 1);
            if i < 10 && j < 10 {
                format!("{prefix}{i}{j}")
            } else {
                format!("{prefix}_{i}_{j}")
            }
        }
    }

    fn prefix(b: Block) -> &'static str {
        match b {
            Block::Q => "q",
            Block::Qd => "qd",
            Block::M => "M",
            Block::Minv => "Minv",
            Block::B => "B",
            Block::C => "C",
            Block::G => "G",
            Block::Cor => "Cor",
        }
    }

    /// A one-line list of the available names, for error messages.
    pub fn help(&self) -> String {
        let n = self.n;
        let p = self.n_pairs();
        let two = |pre: &str, r: usize, c: usize| {
            if r == 0 || c == 0 {
                format!("{pre} (none)")
            } else if r < 10 && c < 10 {
                format!("{pre}11..{pre}{r}{c}")
            } else {
                format!("{pre}_1_1..{pre}_{r}_{c}")
            }
        };
        format!(
            "q1..q{n}, qd1..qd{n}, {}, {}, {} (Coriolis terms, column = pair index), {} (centrifugal), G1..G{n}, {} (Coriolis matrix), pi",
            two("M", n, n),
            two("Minv", n, n),
            two("B", n, p),
            two("C", n, n),
            two("Cor", n, n)
        )
    }

    /// The slot of a name, or why the name is not available.
    pub fn resolve(&self, name: &str) -> Result<usize, String> {
        // Longest prefixes first.
        let table: [(&str, Block); 8] = [
            ("Minv", Block::Minv),
            ("Cor", Block::Cor),
            ("qd", Block::Qd),
            ("q", Block::Q),
            ("M", Block::M),
            ("B", Block::B),
            ("C", Block::C),
            ("G", Block::G),
        ];
        let unknown = || format!("unknown name `{name}`; available: {}", self.help());
        for (prefix, block) in table {
            let Some(rest) = name.strip_prefix(prefix) else {
                continue;
            };
            if rest.is_empty() || !rest.chars().all(|c| c.is_ascii_digit() || c == '_') {
                continue;
            }
            let (rows, cols) = self.shape(block);
            let vector = matches!(block, Block::Q | Block::Qd | Block::G);
            let idx: Vec<usize> = if rest.contains('_') {
                let parts: Vec<&str> = rest.trim_start_matches('_').split('_').collect();
                match parts
                    .iter()
                    .map(|p| p.parse::<usize>())
                    .collect::<Result<Vec<_>, _>>()
                {
                    Ok(v) => v,
                    Err(_) => return Err(unknown()),
                }
            } else if vector {
                match rest.parse::<usize>() {
                    Ok(v) => vec![v],
                    Err(_) => return Err(unknown()),
                }
            } else if rest.len() == 2 {
                rest.chars().map(|c| c as usize - '0' as usize).collect()
            } else {
                return Err(format!(
                    "`{name}` is ambiguous: write two-index names with underscores, e.g. `{prefix}_1_2`"
                ));
            };
            let k = match (vector, idx.as_slice()) {
                (true, [i]) if (1..=rows).contains(i) => i - 1,
                (false, [i, j]) if (1..=rows).contains(i) && (1..=cols).contains(j) => {
                    (i - 1) * cols + (j - 1)
                }
                _ => {
                    return Err(format!(
                    "`{name}` is out of range: `{prefix}` is {rows}×{cols} for this {}-joint chain",
                    self.n
                ))
                }
            };
            return Ok(self.offset(block) + k);
        }
        Err(unknown())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolves_names() {
        let l = VarLayout::new(2);
        assert_eq!(l.resolve("q1"), Ok(0));
        assert_eq!(l.resolve("qd2"), Ok(3));
        assert_eq!(l.resolve("M11"), Ok(4));
        assert_eq!(l.resolve("M_2_1"), Ok(6));
        assert_eq!(l.resolve("Minv22"), Ok(11));
        assert_eq!(l.resolve("B21"), Ok(13));
        assert_eq!(l.resolve("C21"), Ok(16));
        assert_eq!(l.resolve("G2"), Ok(19));
        assert_eq!(l.resolve("Cor12"), Ok(21));
        assert_eq!(l.len(), 24);
        assert!(l.resolve("M13").unwrap_err().contains("out of range"));
        assert!(l.resolve("B12").unwrap_err().contains("out of range"));
        assert!(l.resolve("q3").is_err());
        assert!(l.resolve("phi1").unwrap_err().contains("available"));
        for s in 0..l.len() {
            assert_eq!(l.resolve(&l.name_of(s)), Ok(s), "{}", l.name_of(s));
        }
        let l = VarLayout::new(12);
        assert!(l.resolve("M111").unwrap_err().contains("ambiguous"));
        assert_eq!(l.resolve("q12"), Ok(11));
        for s in 0..l.len() {
            assert_eq!(l.resolve(&l.name_of(s)), Ok(s), "{}", l.name_of(s));
        }
    }
}
