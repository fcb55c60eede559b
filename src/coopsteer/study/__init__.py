"""The virtual user study: design, Table 2, Figs. 5-11, statistics and the report."""
