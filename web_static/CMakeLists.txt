# web_static: see README (filled in by the web_static work)
