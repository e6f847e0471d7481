# Wording: every sentence the wearer hears (answers, the scan summary, the dialogue's prompts,
# the daemon's notices), composed from guidance's reports.
hida_add_module(wording
  SOURCES answers.cpp summary.cpp lines.cpp
  PUBLIC_LIBS hida::guidance hida::core)
