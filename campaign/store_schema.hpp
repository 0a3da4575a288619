#pragma once
// The SQL that creates the campaign store (schema version kStoreSchemaVersion, store.hpp):
// CREATE ... IF NOT EXISTS statements, safe to run on an existing store.

namespace grains::campaign {

extern const char* const kStoreSchemaSql;

}  // namespace grains::campaign
