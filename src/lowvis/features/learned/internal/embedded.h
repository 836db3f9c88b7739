// Table texts compiled in from data/descriptors/*.txt (generated embedded_tables.cc).
#pragma once

namespace lowvis::internal {

struct EmbeddedTableText {
  const char* name;  // file stem, e.g. "bad-256"
  const char* text;  // the whole file
};

extern const EmbeddedTableText kEmbeddedTables[];
extern const int kEmbeddedTableCount;

}  // namespace lowvis::internal
