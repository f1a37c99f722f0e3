"""``mgtool sweep``: parameter studies over grids or samples (docs/sweep.md)."""
from __future__ import annotations

from .cli import register
from .errors import ParameterError


def cmd_sweep(args):
    from .loading import load_model
    from .params import parse_assignments
    from .report import write_json
    from .simulate import SolverOptions
    from .sweep import Study, parse_axis, parse_range, plot_quantity, plot_regime_map, read_points, \
        run_sweep, sample_points
    model = load_model(args.model)
    base = {}
    if args.params:
        p = model.default_params().load(args.params)
        base = {k: v for k, v in p.items() if v != p.specs[k].default}
    if args.set:
        base.update(parse_assignments(args.set))
    model.default_params().replace(**base)  # unknown names / bad values: ParameterError now
    compute = tuple(c.strip() for c in args.compute.split(",") if c.strip())
    axes = tuple(parse_axis(g) for g in args.grid)
    sources = sum(bool(x) for x in (axes, args.points, args.sample))
    if sources != 1:
        raise ParameterError("give the points one way: --grid axes, --points FILE.csv, or --sample with --vary")
    names, points, sampling = (), (), {}
    if args.points:
        names, pts = read_points(args.points)
        points = tuple(pts)
        sampling = {"method": "csv"}
    elif args.sample:
        parts = args.sample.split(":")
        try:
            method, n = parts[0], int(parts[1])
            seed = int(parts[2]) if len(parts) > 2 else args.seed
        except (IndexError, ValueError):
            raise ParameterError(f"--sample expects METHOD:N[:SEED] (METHOD lhs or random), got {args.sample!r}") from None
        ranges = dict(parse_range(v) for v in args.vary)
        names, pts = sample_points(ranges, n, method, seed)
        points = tuple(pts)
        sampling = {"method": method, "n": n, "seed": seed,
                    "ranges": {k: list(v) for k, v in ranges.items()}}
    elif args.vary:
        raise ParameterError("--vary gives sampling ranges; use it with --sample")
    opts = SolverOptions(method=args.method, rtol=args.rtol, atol=args.atol)
    study = Study(args.model, base, axes, tuple(names), points, compute, opts, args.steady_tol, sampling)
    ds = run_sweep(study, args.out, executor=args.executor, workers=args.workers,
                   progress=not args.no_progress, checkpoint=args.checkpoint)
    done, failed, total = ds.attrs["points_done"], ds.attrs["points_failed"], ds.attrs["points_total"]
    print(f"study written to {args.out}: {done}/{total} points, {failed} failed")
    if args.plot:
        dims = [d for d in ds["status"].dims]
        if len(dims) == 2:
            plot_regime_map(ds, dims[0], dims[1], args.plot, f"{model.name}: regime map")
        elif len(dims) == 1 and dims[0] != "point":
            plot_quantity(ds, args.plot_var, dims[0], args.plot)
        else:
            raise ParameterError("--plot draws one axis (quantity) or two axes (regime map) of a grid")
        print(f"plot written to {args.plot}")
    if args.json:
        write_json({"out": args.out, "points_done": done, "points_failed": failed, "points_total": total,
                    "model": model.name, "compute": list(compute)}, args.json)
    return 0 if failed == 0 else 1


@register
def add(sub, common):
    sp = sub.add_parser("sweep", help="parameter study over a grid or a sample, resumable (netCDF output)")
    common(sp)
    sp.add_argument("--grid", action="append", default=[], metavar="NAME=SPEC",
                    help="grid axis: v1,v2,... | lin:A:B:N | geom:A:B:N (SI); repeat for more axes")
    sp.add_argument("--points", metavar="FILE.csv", help="points to evaluate: header of names, one row each")
    sp.add_argument("--sample", metavar="METHOD:N[:SEED]", help="Monte-Carlo sample: lhs or random, N points")
    sp.add_argument("--vary", action="append", default=[], metavar="NAME=LO:HI",
                    help="sampling range (NAME=geom:LO:HI for log-uniform); repeatable")
    sp.add_argument("--seed", type=int, default=0, help="random seed of --sample (default 0)")
    sp.add_argument("--compute", default="steady",
                    help="comma list of steady, margins, spectrum, floquet (default steady)")
    sp.add_argument("--out", required=True, metavar="STUDY.nc", help="dataset to write (netCDF-4)")
    sp.add_argument("--executor", default="local",
                    help="local (default), dask://HOST:PORT, tcp://HOST:PORT or a scheduler file PATH.json")
    sp.add_argument("--workers", type=int, default=None, help="local worker processes (default min(2, cpus))")
    sp.add_argument("--checkpoint", type=float, default=60.0,
                    help="rewrite the dataset every this many seconds while running (default 60)")
    sp.add_argument("--steady-tol", type=float, default=1e-7, help="periodicity tolerance of the steady state")
    sp.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    sp.add_argument("--plot", metavar="PATH.png", help="regime map (2 axes) or --plot-var over 1 axis")
    sp.add_argument("--plot-var", default="mesh_force_max", help="quantity plotted over one axis")
    sp.set_defaults(func=cmd_sweep)
