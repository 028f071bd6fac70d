# Pipeline configuration (SPEC section 10): physics, sweep grid per scheme and
# what each figure needs. Placeholder: the pipeline issue fills it and adds
# workflow/schemas/config.schema.yaml.
{}
