"""The one exception type of the client: every non-2xx answer (and a refused stream upgrade)."""
from dataclasses import dataclass
from typing import List, Optional


@dataclass(frozen=True)
class FieldError:
    """One entry of a problem's `errors`: a JSON Pointer into the request (query parameters are
    `/query/<name>`) and what is wrong with it."""
    pointer: str
    detail: str


class ApiError(Exception):
    """An `application/problem+json` answer (RFC 9457), or any other non-2xx answer.

    status, title, detail, type: the problem's members (title falls back to the HTTP reason).
    errors: every bad field as FieldError(pointer, detail); errors_omitted: how many the server
    left out. retry_after: seconds from the Retry-After header (429, 503), else None.
    body: the parsed problem (dict) or the raw text; method and url of the request.
    """

    def __init__(self, status: int, title: str = "", detail: str = "", type: str = "about:blank",
                 errors: Optional[List[FieldError]] = None, errors_omitted: int = 0,
                 retry_after: Optional[float] = None, body=None, method: str = "", url: str = ""):
        self.status = status
        self.title = title
        self.detail = detail
        self.type = type
        self.errors = list(errors or [])
        self.errors_omitted = errors_omitted
        self.retry_after = retry_after
        self.body = body
        self.method = method
        self.url = url
        msg = f"{status} {title}".strip()
        if detail:
            msg += f": {detail}"
        if self.errors:
            msg += " [" + "; ".join(f"{e.pointer}: {e.detail}" for e in self.errors) + "]"
        if method or url:
            msg += f" ({method} {url})".replace("( ", "(")
        super().__init__(msg)

    @property
    def pointers(self) -> List[str]:
        """The pointers of every bad field, in the server's order."""
        return [e.pointer for e in self.errors]

    @classmethod
    def from_answer(cls, status: int, reason: str, headers, body: bytes, method: str = "",
                    url: str = "") -> "ApiError":
        """Builds the error from an HTTP answer: headers is a mapping with lower-case names."""
        import json
        retry_after = None
        ra = headers.get("retry-after")
        if ra is not None:
            try:
                retry_after = float(ra)
            except ValueError:
                retry_after = None  # an HTTP date: not sent by shiptwin
        text = body.decode("utf-8", "replace") if isinstance(body, (bytes, bytearray)) else (body or "")
        problem = None
        ctype = headers.get("content-type", "")
        if "json" in ctype or text.lstrip().startswith("{"):
            try:
                problem = json.loads(text)
            except ValueError:
                problem = None
        if not isinstance(problem, dict):
            return cls(status, reason or "", text.strip()[:1024], retry_after=retry_after,
                       body=text, method=method, url=url)
        errors = [FieldError(str(e.get("pointer", "")), str(e.get("detail", "")))
                  for e in problem.get("errors") or [] if isinstance(e, dict)]
        return cls(int(problem.get("status", status)), str(problem.get("title", reason or "")),
                   str(problem.get("detail", "")), str(problem.get("type", "about:blank")),
                   errors, int(problem.get("errors_omitted", 0) or 0), retry_after, problem,
                   method, url)
