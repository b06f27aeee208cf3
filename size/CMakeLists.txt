# Sizing valve banks (valve-banks.md §3): candidates, the gain rule, the sizing study on the
# study engine, the search (exhaustive and NLopt) and the report.
digihyd_add_library(size
  SOURCES
    bank_candidate.cpp
    bank_search.cpp
    gain_rule.cpp
    sizing_report.cpp
    sizing_study.cpp
  DEPS
    digihyd::study digihyd::valvebank NLopt::nlopt fmt::fmt nlohmann_json::nlohmann_json)
target_link_libraries(digihyd_size PRIVATE yaml-cpp)
