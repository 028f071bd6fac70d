# Figures, tables and reports (sphcore.pipeline.Plan.products): one rule each, named after
# its product (`snakemake fig10`), all made by one script through sphcore.products.make.
# Editing the plotting or analysis code reruns them (param `source`), never a simulation.


for product in PLAN.products.values():

    rule:
        name:
            product.name
        input:
            runs=product.inputs,
            rc=f"{workflow.basedir}/workflow/matplotlibrc",
        output:
            **PLAN.report_outputs(product, report),
            provenance=product.provenance,
        log:
            f"{ROOT}/logs/products/{product.name}.log",
        message:
            product.describe()
        group:
            "products"
        params:
            kind=product.kind,
            options=product.options,
            source=[HASH[code] for code in product.code],
        conda:
            "../envs/sphcore.yaml"
        script:
            "../scripts/product.py"
