# The OpenAPI linter's rules (tests/unit/api/openapi_lint.sh runs `redocly lint` from here).
extends:
  - recommended
rules:
  # The Signal K v1 specification names its REST root with a trailing slash
  # (`endpoints.v1.signalk-http` = http://host/signalk/v1/api/; clients append paths to it).
  no-path-trailing-slash: off
  # POST /signalk/v1/auth/login exists so that Signal K clients learn login is not offered
  # here: it answers 501 (keys go in `Authorization: Bearer`) and has no 2XX answer.
  operation-2xx-response: off
