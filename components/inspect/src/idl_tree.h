/* The parse tree of libcycloneddsidl seen through plain functions: its headers are C only (they
   name enums before defining them), so idl_types.cpp reaches the tree through this file. */
#ifndef TREP_INSPECT_IDL_TREE_H
#define TREP_INSPECT_IDL_TREE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct trep_idl_tree trep_idl_tree;

enum trep_idl_kind {
  TREP_IDL_OTHER,
  TREP_IDL_MODULE,
  TREP_IDL_STRUCT,
  TREP_IDL_ENUM,
  TREP_IDL_TYPEDEF,
  TREP_IDL_TYPEDEF_DECLARATOR, /* what a member names when its type is a typedef */
  TREP_IDL_BASE_TYPE,
  TREP_IDL_STRING,
  TREP_IDL_SEQUENCE
};

enum trep_idl_base {
  TREP_IDL_BOOL,
  TREP_IDL_CHAR,
  TREP_IDL_OCTET,
  TREP_IDL_INT16,
  TREP_IDL_UINT16,
  TREP_IDL_INT32,
  TREP_IDL_UINT32,
  TREP_IDL_INT64,
  TREP_IDL_UINT64,
  TREP_IDL_FLOAT,
  TREP_IDL_DOUBLE,
  TREP_IDL_UNSUPPORTED_BASE /* int8, wchar, long double, any */
};

/* Parses `text` (no preprocessor: #include and #define are errors); returns 0 or the library's
   negative return code. The library prints its diagnostics to stderr. Unannotated structures are
   final (Fast DDS 2.9's plain CDR). */
int trep_idl_parse(const char* text, trep_idl_tree** tree);
void trep_idl_free(trep_idl_tree* tree);
const void* trep_idl_root(const trep_idl_tree* tree);

enum trep_idl_kind trep_idl_kind_of(const void* node);
const char* trep_idl_construct(const void* node); /* "union", "bounded string", "forward struct", ... */
const char* trep_idl_name(const void* node);      /* NULL for nodes without one */
uint32_t trep_idl_line(const void* node);
const void* trep_idl_next(const void* node);
const void* trep_idl_parent(const void* node);

const void* trep_idl_module_definitions(const void* module);
const void* trep_idl_struct_members(const void* structure);
int trep_idl_struct_has_base(const void* structure);
int trep_idl_struct_is_final(const void* structure);
const void* trep_idl_member_type(const void* member);
const void* trep_idl_member_declarators(const void* member);
int trep_idl_member_is_plain(const void* member); /* not @optional, not @external */
/* Array dimensions of a declarator (0 for a plain one), at most `capacity` written to `dims`. */
size_t trep_idl_declarator_dims(const void* declarator, uint32_t* dims, size_t capacity);
const void* trep_idl_enumerators(const void* enumeration);
uint32_t trep_idl_enumerator_value(const void* enumerator);
const void* trep_idl_typedef_type(const void* typedef_declarator); /* the type a typedef declarator names */
enum trep_idl_base trep_idl_base_of(const void* base_type);
const char* trep_idl_base_name(const void* base_type); /* "int8", "long double", ... */
uint32_t trep_idl_bound(const void* string_or_sequence); /* 0: unbounded */
const void* trep_idl_sequence_element(const void* sequence);

#ifdef __cplusplus
}
#endif

#endif
