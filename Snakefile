# Pipeline of SPEC section 10. Placeholder: the pipeline issue adds the runs,
# figures, tables and reports (workflow/rules/*.smk) and fills config.yaml.
configfile: "config.yaml"


rule all:
    input: []
