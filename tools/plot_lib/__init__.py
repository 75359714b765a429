"""tools/plot and tools/report: figures and results pages from a cyclo results database or a
`cyclo simulate` output directory. Modules: queries (every query against the schema's
tables), source (reading), labels (names and units), draw (figure helpers), series_plots
(timeseries, spectrum), study_plots (sweep, heatmap), profile_plot (wheel profile), cli (the
command line of tools/plot); report (tools/report), report_plots (its sweep figures),
report_page (its HTML, with report.css and report.js), nightly_index (the nightly page)."""
