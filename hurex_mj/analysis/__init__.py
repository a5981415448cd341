"""Layer 6, analysis: metrics of a run, the paper's targets, figures and REPORT.md, from RunLogs and records."""
