"""How the service answers ``POST /v1/plan``: the request mapped to the library's input, the
answer (service), its cache, the solver processes (pool) and what they run (worker), the
output formats and their renderers."""
