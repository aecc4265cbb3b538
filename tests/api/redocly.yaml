# The lint of openapi.redocly_lint (tests/api/CMakeLists.txt): Redocly's
# recommended rules as they are, every warning counting as a failure.
extends:
  - recommended
