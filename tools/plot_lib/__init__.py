"""tools/plot: the paper's figures from a cyclo results database or a `cyclo simulate`
output directory. Modules: source (reading), labels (names and units), draw (figure
helpers), series_plots (timeseries, spectrum), study_plots (sweep, heatmap),
profile_plot (wheel profile), cli (the command line)."""
