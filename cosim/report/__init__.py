"""The reproduction report: the papers' figures and claims tables from results/ (make report)."""
