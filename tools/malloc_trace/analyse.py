#!/usr/bin/env python3
"""Reads a malloc_trace.so record (tools/malloc_trace/trace_soak.sh writes one) and answers the
soak's memory questions (docs/reliability.md, "Soak").

  analyse.py DIR threads          calls per thread and op; who frees what another thread allocated
  analyse.py DIR arenas           allocations per thread and malloc arena; realloc size changes
  analyse.py DIR live [STEP_S]    live bytes over time: 4 kB blocks, blocks <= 256 B, larger ones
  analyse.py DIR top ARENA [T_S]  each allocation that raised ARENA's highest address after T_S
  analyse.py DIR diff TA TB       the live set at TB minus at TA (seconds), by thread, size, call site

DIR holds mt.PID.bin, mt.PID.maps and threads.txt ("tid name" lines). Call sites are the nearest
symbol of libddsc's (the Debian build has no debug symbols: static functions show as the exported
symbol before them). Arena: 'main' or the 64 MB-aligned base of a thread arena, in hex.
"""
import bisect, collections, glob, struct, subprocess, sys

REC = struct.Struct('<QQQQII4Q')
OPS = {1: 'malloc', 2: 'free', 3: 'realloc'}


def load(d):
    binf = glob.glob(f'{d}/mt.*.bin')[0]
    raw = open(binf, 'rb').read()
    ev = [REC.unpack_from(raw, i) for i in range(0, len(raw) - REC.size + 1, REC.size)]
    names = {int(t): n for t, n in (l.split(maxsplit=1) for l in open(f'{d}/threads.txt') if l.strip())}
    libs = []
    for l in open(binf.replace('.bin', '.maps')):
        m = l.split()
        a, b = (int(x, 16) for x in m[0].split('-'))
        if len(m) > 5:
            libs.append((a, b, int(m[2], 16), m[5]))
    return ev, {k: v.strip() for k, v in names.items()}, libs


_syms = {}


def sym(libs, x):
    for a, b, off, path in libs:
        if a <= x < b:
            if path not in _syms:
                s = []
                for flag in (['-D'], []):
                    out = subprocess.run(['nm', *flag, '--defined-only', path], capture_output=True, text=True).stdout
                    s += [(int(p[0], 16), p[2]) for p in (l.split() for l in out.splitlines())
                          if len(p) == 3 and p[1] in 'TtWi']
                _syms[path] = sorted(s)
            v = x - a + off
            s = _syms[path]
            i = bisect.bisect_right(s, (v, '~')) - 1
            return f"{path.split('/')[-1]}:{s[i][1]}+{v - s[i][0]:#x}" if i >= 0 else f'{path}+{v:#x}'
    return hex(x)


def arena(p):
    return 'main' if p >> 40 < 0x7f else hex(p & ~((1 << 26) - 1))


def threads(ev, nm, libs):
    print('calls per (thread, op):')
    for (th, op), n in sorted(collections.Counter((nm(e[4]), OPS[e[5]]) for e in ev).items()):
        print(f'  {th:12s} {op:8s} {n}')
    owner, pairs = {}, collections.Counter()
    for t, p, o, sz, tid, op, *bt in ev:
        if op == 2 and p in owner:
            at, s = owner.pop(p)
            if at != tid:
                pairs[(nm(at), nm(tid), s)] += 1
        elif op in (1, 3):
            if op == 3 and o:
                owner.pop(o, None)
            owner[p] = (tid, sz)
    print('freed by another thread than the one that allocated (allocating thread, freeing thread, size):')
    for k, n in pairs.most_common(12):
        print(f'  {n:7d} {k}')


def arenas(ev, nm, libs):
    c = collections.Counter((nm(e[4]), OPS[e[5]], arena(e[1])) for e in ev if e[5] in (1, 3) and e[1])
    for k, n in sorted(c.items()):
        print(f'  {n:7d} {k}')
    owner, rc = {}, collections.Counter()
    for t, p, o, sz, tid, op, *bt in ev:
        if op == 1:
            owner[p] = (tid, sz)
        elif op == 2:
            owner.pop(p, None)
        else:
            ot, osz = owner.pop(o, (0, 0)) if o else (0, 0)
            rc[(nm(tid), nm(ot) if o else 'NULL', osz, sz, 'in place' if p == o else 'moved', arena(p))] += 1
            owner[p] = (tid, sz)
    print('realloc (thread, owner of the old block, old size, new size, in place / moved, arena):')
    for k, n in rc.most_common(12):
        print(f'  {n:7d} {k}')


def live(ev, nm, libs, step=1.0):
    t0, cur, tot, last = ev[0][0], {}, 0, None
    for t, p, o, sz, tid, op, *bt in ev:
        if op == 2 or (op == 3 and o):
            q = p if op == 2 else o
            tot -= cur.pop(q, 0)
            if op == 2:
                continue
        if p:
            cur[p] = sz
            tot += sz
        k = int((t - t0) / 1e9 / step)
        if k != last:
            last = k
            by = collections.Counter('4k' if s == 4096 else 'le256' if s <= 256 else 'other' for s in cur.values())
            b = collections.Counter()
            for s in cur.values():
                b['4k' if s == 4096 else 'le256' if s <= 256 else 'other'] += s
            print(f'{k * step:7.1f} s  live {tot:8d} B in {len(cur):5d} blocks: 4 kB x{by["4k"]:3d}, '
                  f'<= 256 B {b["le256"]:7d} B, other {b["other"]:7d} B')


def top(ev, nm, libs, base, after=0.0):
    base = int(base, 16)
    t0, hi = ev[0][0], 0
    for t, p, o, sz, tid, op, *bt in ev:
        if op == 2 or not p or (p & ~((1 << 26) - 1)) != base:
            continue
        if p + sz > hi:
            if hi and (t - t0) / 1e9 >= after:
                print(f'{(t - t0) / 1e9:8.3f} s  top +{p + sz - hi:5d} to {p + sz - base:#x} by {nm(tid)} '
                      f'{OPS[op]} {sz} B at {sym(libs, bt[1])}')
            hi = p + sz
    print(f'highest address {hi - base:#x}')


def diff(ev, nm, libs, ta, tb):
    t0, cur, snaps = ev[0][0], {}, {}
    for t, p, o, sz, tid, op, *bt in ev:
        s = (t - t0) / 1e9
        for x in (ta, tb):
            if s >= x and x not in snaps:
                snaps[x] = dict(cur)
        if op == 2 or (op == 3 and o):
            cur.pop(p if op == 2 else o, None)
            if op == 2:
                continue
        if p:
            cur[p] = (sz, nm(tid), sym(libs, bt[1]))
    snaps.setdefault(tb, dict(cur))
    ca, cb = (collections.Counter(v for v in snaps[x].values()) for x in (ta, tb))
    keys = sorted(set(ca) | set(cb), key=lambda k: -(cb[k] - ca[k]) * k[0])
    for k in keys[:12]:
        print(f'{(cb[k] - ca[k]) * k[0]:+8d} B  blocks {ca[k]} -> {cb[k]}  size {k[0]}, {k[1]}, {k[2]}')


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    ev, names, libs = load(sys.argv[1])
    nm = lambda tid: names.get(tid, str(tid))
    cmd, args = sys.argv[2], sys.argv[3:]
    if cmd == 'threads':
        threads(ev, nm, libs)
    elif cmd == 'arenas':
        arenas(ev, nm, libs)
    elif cmd == 'live':
        live(ev, nm, libs, float(args[0]) if args else 1.0)
    elif cmd == 'top':
        top(ev, nm, libs, args[0], float(args[1]) if len(args) > 1 else 0.0)
    elif cmd == 'diff':
        diff(ev, nm, libs, float(args[0]), float(args[1]))
    else:
        sys.exit(__doc__)


if __name__ == '__main__':
    main()
