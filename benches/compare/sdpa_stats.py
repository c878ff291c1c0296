#!/usr/bin/env python3
"""What Clarabel is given, per synthesis problem (issue 17's formulation levers).

Reads the SDPA sparse files `lpvkit synth --sdpa DIR` writes (lmi-core's own
export of the lowered problem) and prints, per file: the scalar unknowns
(and how many appear in some block), the LMI blocks by size, the svec rows
Clarabel's PSD cones hold, the coefficient entries, and how many blocks are
exact copies of an earlier one (same entries of F_0 … F_m, compared as
text). Standard library only; not part of `cargo test`.

    lpvkit synth --design designs/tiago_head.toml --out /tmp/g --sdpa /tmp/sdpa --quiet
    python3 benches/compare/sdpa_stats.py /tmp/sdpa/*.dat-s
"""
import collections
import sys


def load(path):
    lines = [l for l in open(path) if not l.startswith(('"', '*'))]
    m = int(lines[0].split()[0])
    nb = int(lines[1].split()[0])
    sizes = lines[2]
    for ch in ',{}()':
        sizes = sizes.replace(ch, ' ')
    bs = [int(x) for x in sizes.split()[:nb]]
    ent = collections.defaultdict(list)  # block -> [(matrix, i, j, value text)]
    for l in lines[4:]:
        p = l.split()
        if len(p) < 5:
            continue
        ent[int(p[1])].append((int(p[0]), int(p[2]), int(p[3]), p[4]))
    return m, bs, ent


def main(paths):
    for f in paths:
        m, bs, ent = load(f)
        copies = collections.Counter(tuple(sorted(es)) for es in ent.values())
        dup = sum(c - 1 for c in copies.values() if c > 1)
        psd = [abs(x) for x in bs if x > 0]
        lp = sum(abs(x) for x in bs if x < 0)
        rows = sum(d * (d + 1) // 2 for d in psd) + lp
        used = {k for es in ent.values() for (k, _, _, _) in es if k > 0}
        nnz = sum(1 for es in ent.values() for e in es if e[0] > 0)
        by_size = ', '.join(f'{c} × {d}×{d}' for d, c in sorted(collections.Counter(psd).items()))
        print(f'{f.rsplit("/", 1)[-1]}: {m} scalar unknowns ({len(used)} in some block), '
              f'{len(bs)} blocks ({by_size}; LP rows {lp}), {rows} svec rows, '
              f'{nnz} coefficient entries ({nnz / (rows * m):.2%} of rows × unknowns), '
              f'blocks identical to an earlier one: {dup}')


if __name__ == '__main__':
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
