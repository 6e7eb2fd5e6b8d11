"""Figures (matplotlib, Agg canvas): half-sections, iso-eta maps, comparisons and task designs.  The only
subpackage that imports matplotlib."""
