# Checks of the repository itself rather than of a module.
add_test(NAME Format.EverySourceIsFormatted COMMAND bash ${HIDA_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties(Format.EverySourceIsFormatted PROPERTIES LABELS repo TIMEOUT 120)
