# Checks of the repository itself rather than of a module.
add_test(NAME Format.EverySourceIsFormatted COMMAND bash ${HIDA_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties(Format.EverySourceIsFormatted PROPERTIES LABELS repo TIMEOUT 120)
add_test(NAME Wording.EverySpokenSentenceIsInTheWordingModule COMMAND bash ${HIDA_SOURCE_DIR}/scripts/check_wording.sh)
set_tests_properties(Wording.EverySpokenSentenceIsInTheWordingModule PROPERTIES LABELS repo TIMEOUT 60)
