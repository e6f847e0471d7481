// The command vocabulary: every phrase the grammar can say parses to a command, typed variants
// forgive case/punctuation/digits, and anything else is unknown.
#include <gtest/gtest.h>

#include "hida/core/labels.hpp"
#include "hida/voice/voice.hpp"

using namespace hida::voice;

TEST(Commands, EveryGrammarPhraseParses) {
  const auto phrases = command_phrases();
  ASSERT_GT(phrases.size(), 60u);
  for (const auto& p : phrases) EXPECT_NE(parse_command(p).kind, CommandKind::unknown) << p;
}

TEST(Commands, SynonymsMapToScanNetClasses) {
  auto cls = [](std::string_view t) { return parse_command(t).class_index; };
  EXPECT_EQ(cls("find the couch"), *hida::class_from_name("sofa"));
  EXPECT_EQ(cls("find sofa"), *hida::class_from_name("sofa"));
  EXPECT_EQ(cls("find the fridge"), *hida::class_from_name("refrigerator"));
  EXPECT_EQ(cls("where is the bookcase"), *hida::class_from_name("bookshelf"));
  EXPECT_EQ(cls("find a shower curtain"), *hida::class_from_name("shower curtain"));
  EXPECT_EQ(cls("find the tub"), *hida::class_from_name("bathtub"));
  EXPECT_EQ(cls("find the office desk"), *hida::class_from_name("desk"));
  EXPECT_EQ(cls("where is the writing desk"), *hida::class_from_name("desk"));
  EXPECT_EQ(parse_command("find the couch").kind, CommandKind::find);
  // Every ScanNet class is findable by its own name, but the floor (where the wearer stands;
  // as a grammar word it was heard for "door").
  EXPECT_EQ(parse_command("find the floor").kind, CommandKind::unknown);
  for (const auto& c : hida::kClasses) {
    if (c.name == "otherfurniture" || c.name == "floor") continue;  // "furniture"; see above
    EXPECT_EQ(cls("find the " + std::string(c.name)), *hida::class_from_name(c.name)) << c.name;
  }
  EXPECT_EQ(cls("find furniture"), *hida::class_from_name("otherfurniture"));
}

TEST(Commands, TypedFormsForgiveCaseDigitsAndUnits) {
  EXPECT_EQ(parse_command("Find the Couch!"), parse_command("find the couch"));
  EXPECT_EQ(parse_command("  START  "), parse_command("start"));
  EXPECT_EQ(parse_command("stop, please"), parse_command("stop"));
  UserCommand r = parse_command("set range 3 m");
  EXPECT_EQ(r.kind, CommandKind::set_range);
  EXPECT_DOUBLE_EQ(r.range_m, 3.0);
  EXPECT_EQ(parse_command("set range three meters"), r);
  EXPECT_EQ(parse_command("set range three"), r);
  EXPECT_DOUBLE_EQ(parse_command("set range 2.5 metres").range_m, 2.5);
  EXPECT_EQ(parse_command("set range - 3 m"), r);  // a dash on its own is punctuation
  EXPECT_EQ(parse_command("What is around?").kind, CommandKind::obstacles);
  EXPECT_EQ(parse_command("where can I go").kind, CommandKind::obstacles);
  EXPECT_EQ(parse_command("cancel").kind, CommandKind::stop);
  EXPECT_EQ(parse_command("tell me more").kind, CommandKind::more);
  EXPECT_EQ(parse_command("Help me!").kind, CommandKind::help);
  EXPECT_EQ(parse_command("what can I say?").kind, CommandKind::help);
  EXPECT_EQ(parse_command("In feet.").kind, CommandKind::feet);
  EXPECT_EQ(parse_command("set units metres").kind, CommandKind::metres);
  EXPECT_EQ(parse_command("set units meters").kind, CommandKind::metres);
  EXPECT_EQ(parse_command("set units steps").kind, CommandKind::steps);
}

TEST(Commands, AnythingElseIsUnknown) {
  for (const char* t :
       {"", "   ", "make me a sandwich", "find the elephant", "set range", "set range 0",
        "set range 50 meters", "set range nan", "set range three parsecs", "start start",
        "set range -5", "set range -5 meters", "find", "set units", "set units parsecs",
        "\xff\xfe garbage \x01"})
    EXPECT_EQ(parse_command(t).kind, CommandKind::unknown) << t;
}

TEST(Commands, GrammarNamesEveryPhraseWord) {
  const std::string g = command_grammar();
  EXPECT_NE(g.find("public <command>"), std::string::npos);
  for (const auto& p : command_phrases())
    for (size_t b = 0, e; b < p.size(); b = e + 1) {
      e = p.find(' ', b);
      if (e == std::string::npos) e = p.size();
      EXPECT_NE(g.find(p.substr(b, e - b)), std::string::npos) << p;
    }
}

TEST(Commands, EveryPhraseIsAskedBackAsWordsThatMeanIt) {
  for (const std::string& p : command_phrases()) {
    const UserCommand c = parse_command(p);
    EXPECT_EQ(parse_command(command_words(c)), c) << p;
  }
  EXPECT_EQ(command_words(parse_command("where is the couch")), "find the sofa");
  EXPECT_EQ(command_words(parse_command("set rate 200")), "");  // typed only: never asked back
}

TEST(Commands, RivalGrammarLeavesOutEveryWayOfSayingTheCommand) {
  const std::string all = command_grammar();
  EXPECT_EQ(all.find("yes"), std::string::npos);  // answers only while a question waits
  EXPECT_NE(command_grammar({}, true).find("yes | no"), std::string::npos);
  const std::string rivals = command_grammar(parse_command("find the sofa"));
  EXPECT_EQ(rivals.find("couch"), std::string::npos);
  EXPECT_EQ(rivals.find("sofa"), std::string::npos);
  EXPECT_NE(rivals.find("chair"), std::string::npos);
  const std::string no_start = command_grammar(parse_command("scan"));
  EXPECT_EQ(no_start.find("start"), std::string::npos);
  EXPECT_NE(no_start.find("stop"), std::string::npos);
  const std::string no_four = command_grammar(parse_command("set range four"));
  EXPECT_EQ(no_four.find("four"), std::string::npos);
  EXPECT_NE(no_four.find("five"), std::string::npos);
}
