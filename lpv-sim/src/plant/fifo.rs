//! The loop delay: a FIFO of command vectors.

/// A fixed-length FIFO of `d` vectors of length `n` (the loop delay): what
/// goes in at step `k` comes out at step `k + d`; it starts filled with `init`.
#[derive(Debug, Clone)]
pub(crate) struct Fifo {
    d: usize,
    n: usize,
    buf: Vec<f64>,
    head: usize,
}

impl Fifo {
    pub(crate) fn new(d: usize, init: &[f64]) -> Fifo {
        let n = init.len();
        let mut buf = Vec::with_capacity(d * n);
        for _ in 0..d {
            buf.extend_from_slice(init);
        }
        Fifo { d, n, buf, head: 0 }
    }
    /// Pushes `x` and writes the vector pushed `d` steps ago into `out`
    /// (`x` itself when `d = 0`).
    pub(crate) fn push(&mut self, x: &[f64], out: &mut [f64]) {
        if self.d == 0 {
            out.copy_from_slice(x);
            return;
        }
        let slot = &mut self.buf[self.head * self.n..(self.head + 1) * self.n];
        out.copy_from_slice(slot);
        slot.copy_from_slice(x);
        self.head = (self.head + 1) % self.d;
    }
}
