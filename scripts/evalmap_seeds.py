#!/usr/bin/env python3
"""`s2d evalmap` once per VO RANSAC seed, and the median and range of every map row.

On hard real footage one VO run can land centimetres from the next one with
another RANSAC seed, and the map with it; a single evalmap run hides that.
This runs `s2d evalmap SEQUENCE` with `vo: random_seed: N` for each seed (on
top of --config, through `extends:`), reads each run's report.md and prints,
per (poses, landmark depth, min confidence, backend) row, the map's accuracy
median and completeness over the seeds: median [min-max], then each seed's.
The table is also written to OUT/summary.md. Usage:
  /usr/bin/python3 scripts/evalmap_seeds.py SEQUENCE [--seeds 0,1,2,3] [--config C]
      [-o OUT] [--s2d build/apps/s2d] [-- any other evalmap options]
"""
import argparse
import os
import statistics
import subprocess
import sys


def read_map_rows(report):
    """{(poses, landmark depth, min confidence, backend): (median m, completeness %)}
    and the Sim(3) ATE (m, or None) from an evalmap report.md."""
    with open(report) as f:
        lines = [line.strip() for line in f]
    rows, ate, header = {}, None, None
    for line in lines:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("| ATE (Sim(3), RMSE) |"):
            ate = float(cells[1].split()[0])
        elif line.startswith("| poses | landmark depth | min confidence | backend |"):
            header = cells
        elif header and line.startswith("|---"):
            continue
        elif header and line.startswith("|"):
            if len(cells) != len(header):
                header = None
                continue
            row = dict(zip(header, cells))
            key = (row["poses"], row["landmark depth"], row["min confidence"], row["backend"])
            completeness = next(v for k, v in row.items() if k.startswith("completeness"))
            rows[key] = (float(row["accuracy median (m)"]), float(completeness.rstrip(" %")))
        else:
            header = None
    if not rows:
        raise SystemExit(f"{report}: no map table (a row per poses / landmark depth / backend)")
    return rows, ate


def spread(values, digits):
    if len(values) == 1:
        return f"{values[0]:.{digits}f}"
    return (f"{statistics.median(values):.{digits}f} "
            f"[{min(values):.{digits}f}-{max(values):.{digits}f}]")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sequence")
    parser.add_argument("--seeds", default="0,1,2,3", help="VO RANSAC seeds, comma-separated")
    parser.add_argument("--config", help="densemap config the seeds go on top of")
    parser.add_argument("-o", "--output", default="out/evalmap_seeds")
    parser.add_argument("--s2d", default="build/apps/s2d", help="the s2d binary")
    args, evalmap_options = parser.parse_known_args()
    if evalmap_options[:1] == ["--"]:
        evalmap_options = evalmap_options[1:]
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        raise SystemExit(f"--seeds {args.seeds}: not a comma-separated list of integers")
    if args.config and not os.path.isfile(args.config):
        raise SystemExit(f"{args.config}: no such config file")
    os.makedirs(args.output, exist_ok=True)
    runs = {}
    for seed in seeds:
        config = os.path.join(args.output, f"seed{seed}.yaml")
        with open(config, "w") as f:
            if args.config:
                f.write(f"extends: {os.path.abspath(args.config)}\n")
            f.write(f"vo:\n  random_seed: {seed}\n")
        out = os.path.join(args.output, f"seed{seed}")
        log = out + ".log"
        command = [args.s2d, "evalmap", args.sequence, "--config", config, "-o", out]
        print(f"[evalmap_seeds] seed {seed}: {' '.join(command + evalmap_options)}",
              file=sys.stderr, flush=True)
        with open(log, "w") as f:
            status = subprocess.call(command + evalmap_options, stdout=f, stderr=subprocess.STDOUT)
        if status != 0:
            raise SystemExit(f"seed {seed}: s2d evalmap failed (exit {status}), see {log}")
        runs[seed] = read_map_rows(os.path.join(out, "report.md"))
    keys = [k for k in runs[seeds[0]][0] if all(k in rows for rows, _ in runs.values())]
    table = [f"`s2d evalmap {args.sequence}` with VO RANSAC seeds {args.seeds}"
             + (f" on {args.config}" if args.config else "")
             + (f", options `{' '.join(evalmap_options)}`" if evalmap_options else "") + ":",
             "",
             "| poses | landmark depth | min confidence | backend | accuracy median (m) | "
             "completeness (%) | per seed: median (completeness) |",
             "|---|---|---|---|---|---|---|"]
    for key in keys:
        medians = [runs[s][0][key][0] for s in seeds]
        completeness = [runs[s][0][key][1] for s in seeds]
        per_seed = " / ".join(f"{m:.4f} ({c:.1f} %)" for m, c in zip(medians, completeness))
        table.append(f"| {' | '.join(key)} | {spread(medians, 4)} | {spread(completeness, 1)} | "
                     f"{per_seed} |")
    ates = [runs[s][1] for s in seeds if runs[s][1] is not None]
    if ates:
        table += ["", f"VO ATE (Sim(3), RMSE, m) over the seeds: {spread(ates, 4)}"]
    text = "\n".join(table) + "\n"
    summary = os.path.join(args.output, "summary.md")
    with open(summary + ".tmp", "w") as f:
        f.write(text)
    os.replace(summary + ".tmp", summary)
    print(text, end="")


if __name__ == "__main__":
    main()
