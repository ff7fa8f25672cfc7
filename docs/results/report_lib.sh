# Helpers the report scripts (b2pd_study/report.sh, baselines/report.sh) share; sourced, not run.
analysis() { python -m pixel_b2pd.analysis "$@"; }
# A figure is drawn unless TABLES_ONLY is set, so regenerating a page's tables leaves its figures as they are.
figure() { [ -n "${TABLES_ONLY:-}" ] || analysis "$@" > /dev/null; }
