# Helpers of reports.smk (functions only): the report "cases" (other scenes, dt
# factors, switched-off bounds, hdx sweeps), one netCDF each at
# results/runs/cases/{group}/{name}.nc, expanded from config `reports` and checked
# through sphcore.RunParams when the workflow is read, naming the config key.

CASE_FLAGS = {"L1": "--L1"}  # every other RunParams field f is --f with '_' -> '-'


def _case(group, name, spec, where):
    """One case: config physics, then the case's own options; checked through RunParams."""
    phys = config["physics"]
    fields = {k: phys[k] for k in PHYSICS_FLAGS}
    fields.update({k: v for k, v in spec.items() if k not in ("expect", "measure", "extensions")})
    fields.setdefault("scene", "poiseuille")
    try:
        p = RunParams(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in fields.items()})
        sph_runner.check_combination(p)
    except (ParameterError, TypeError) as exc:
        raise WorkflowError(f"config error: {where}: {exc}") from None
    return {"group": group, "name": name, "fields": fields, "expect": spec.get("expect"),
            "measure": spec.get("measure", "none")}


def _expand_cases():
    """{(group, name): case} from config reports (stability, startup, couette, tak_question)."""
    rep = config.get("reports")
    if not rep:
        return {}
    out = {}

    def add(group, name, spec, where):
        if enabled(spec["scheme"]):  # lagrangian.enabled: false drops its cases too
            out[(group, name)] = _case(group, name, spec, where)

    st = rep["stability"]
    for name, spec in st["cases"].items():
        add("stability", name, spec, f"reports.stability.cases.{name}")
    lim = st["dt_limit"]
    for ext in lim["extensions"]:
        for factor, expect in ((0.9, "converged"), (1.1, "diverged")):
            spec = {k: v for k, v in lim.items() if k != "extensions"}
            spec.update(extension=ext, dt_factor=factor, stability_estimate="spectral", c_visc=1e3, c_force=1e3,
                        expect=expect)
            add("stability", f"dt{factor:g}_{lim['scheme']}_{ext}", spec, "reports.stability.dt_limit")
    for scene, group in (("poiseuille_startup", "startup"), ("couette", "couette")):
        sc = rep[group]
        for k, block in enumerate(sc["runs"]):
            for ext in block["extensions"]:
                for i, h in enumerate(block["h"]):
                    spec = {"scheme": block["scheme"], "extension": ext, "h": h, "hdx": block["hdx"], "scene": scene,
                            **{k2: v for k2, v in sc.items() if k2 != "runs"}, **block.get("options", {})}
                    add(group, f"{block['scheme']}_{ext}_h{label(h)}", spec, f"reports.{group}.runs[{k}]")
    tq = rep["tak_question"]
    for ext in tq["extensions"]:
        for h in tq["h"]:
            for hdx in tq["eulerian_hdx"]:
                add("tak", f"eulerian_{ext}_h{label(h)}_hdx{label(hdx)}",
                    {"scheme": "eulerian", "extension": ext, "h": h, "hdx": hdx, "integrator": "steady"},
                    "reports.tak_question")
            for hdx in tq["lagrangian_hdx"]:
                add("tak", f"rows_{ext}_h{label(h)}_hdx{label(hdx)}",
                    {"scheme": "lagrangian", "extension": ext, "h": h, "hdx": hdx, "model": "rows",
                     "tol": tq["tol"]}, "reports.tak_question")
        for h in tq["particles_h"]:
            add("tak", f"particles_{ext}_h{label(h)}_hdx2",
                {"scheme": "lagrangian", "extension": ext, "h": h, "hdx": 2, "model": "particles",
                 "tol": tq["tol"], "L1": tq["particles_L1"]}, "reports.tak_question")
    return out


CASES = _expand_cases()


def case_paths(group):
    return [f"results/runs/cases/{g}/{n}.nc" for (g, n) in CASES if g == group]


def case_args(wildcards):
    args = []
    for key, value in CASES[(wildcards.group, wildcards.name)]["fields"].items():
        if key == "stability_bound":
            if not value:
                args.append("--no-stability-bound")
            continue
        flag = CASE_FLAGS.get(key, f"--{key.replace('_', '-')}")
        text = ",".join(map(str, value)) if isinstance(value, list) else str(value)
        args.append(f"{flag}={text}")
    return args


def grid_benchmarks():
    """(run file, benchmark file) of every grid run, for speed_vs_error."""
    runs = sorted({run_path(r) for s in SCHEMES if enabled(s) for r in grid_runs(s)})
    return runs, [p.replace("results/runs/", "results/benchmarks/runs/").replace(".nc", ".tsv") for p in runs]



REPORTS = ["speed_vs_error.csv", "speed_vs_error.png", "stability.md", "startup.png", "couette.png",
           "tak_question.png"] if CASES else []
