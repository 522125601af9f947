#!/usr/bin/python3
"""The raw -> steady -> fit job a user writes with pandas + statsmodels, for float-bench-ident.

Reads a raw bench log (comment lines '#'), segments it where the commanded inputs change,
drops the first 0.5 s of every segment, averages the rest (mean and sd per channel), then fits
Fz and Tz on the six inputs with the full second-order basis and prunes it by backward
elimination (drop the term with the largest p-value above 0.05, refit). Prints the seconds of
each stage and the kept terms.
usage: pandas_steady_fit.py RAW.csv
"""
import itertools
import sys
import time

import numpy as np
import pandas as pd
import statsmodels.api as sm

INPUTS = ["eta1", "eta2", "theta1", "theta2", "delta1", "delta2"]


def main(path):
    t0 = time.perf_counter()
    raw = pd.read_csv(path, comment="#")
    t_read = time.perf_counter() - t0
    seg = (raw[INPUTS] != raw[INPUTS].shift()).any(axis=1).cumsum()
    t_start = raw.groupby(seg)["t"].transform("first")
    win = raw[raw["t"] - t_start >= 0.5]
    measured = [c for c in ["Fz", "Tz"] if c in raw.columns]
    g = win.groupby(seg[win.index])
    steady = g[INPUTS].first()
    for c in measured:
        steady[c] = g[c].mean()
        steady[c + "_sd"] = g[c].std()
    steady["samples"] = g.size()
    steady = steady[steady["samples"] >= 20]
    t_steady = time.perf_counter() - t0 - t_read
    terms = {}
    names = []
    cols = []
    x = steady[INPUTS].to_numpy()
    for deg in (1, 2):
        for combo in itertools.combinations_with_replacement(range(6), deg):
            names.append("*".join(INPUTS[i] for i in combo))
            cols.append(np.prod(x[:, list(combo)], axis=1))
    basis = pd.DataFrame(np.column_stack(cols), columns=names, index=steady.index)
    basis = basis.loc[:, basis.std() > 0]
    for c in measured:
        y = steady[c]
        keep = list(basis.columns)
        while True:
            fit = sm.OLS(y, sm.add_constant(basis[keep])).fit()
            p = fit.pvalues.drop("const")
            if p.empty or p.max() <= 0.05:
                break
            keep.remove(p.idxmax())
        terms[c] = (len(keep), fit.rsquared)
    t_fit = time.perf_counter() - t0 - t_read - t_steady
    print("pandas: %d rows, %d setpoints; read %.3f s, steady %.3f s, fit+prune %.3f s, total %.3f s" %
          (len(raw), len(steady), t_read, t_steady, t_fit, time.perf_counter() - t0))
    for c, (k, r2) in terms.items():
        print("  %s: %d terms kept, R2 %.4f" % (c, k, r2))


if __name__ == "__main__":
    main(sys.argv[1])
