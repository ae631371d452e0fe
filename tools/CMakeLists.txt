# tools: see README (filled in by the tools work)
