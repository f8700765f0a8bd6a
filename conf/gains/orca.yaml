# ORCA reads no potential-field gains; the schema's defaults are kept.
defaults:
  - base_gains
