#include "idl_tree.h"

#include <idl/processor.h>
#include <idl/tree.h>
#include <stdlib.h>

struct trep_idl_tree {
  idl_pstate_t* pstate;
};

int trep_idl_parse(const char* text, trep_idl_tree** tree) {
  *tree = NULL;
  idl_pstate_t* pstate = NULL;
  idl_retcode_t rc = idl_create_pstate(IDL_FLAG_ANNOTATIONS | IDL_FLAG_EXTENDED_DATA_TYPES, NULL, &pstate);
  if (rc != IDL_RETCODE_OK) return rc;
  pstate->config.default_extensibility = IDL_FINAL;
  rc = idl_parse_string(pstate, text);
  if (rc == IDL_RETCODE_OK && (*tree = malloc(sizeof(trep_idl_tree))) == NULL) rc = IDL_RETCODE_NO_MEMORY;
  if (rc != IDL_RETCODE_OK) {
    idl_delete_pstate(pstate);
    return rc;
  }
  (*tree)->pstate = pstate;
  return 0;
}

void trep_idl_free(trep_idl_tree* tree) {
  if (tree == NULL) return;
  idl_delete_pstate(tree->pstate);
  free(tree);
}

const void* trep_idl_root(const trep_idl_tree* tree) { return tree->pstate->root; }

enum trep_idl_kind trep_idl_kind_of(const void* node) {
  if (idl_is_module(node)) return TREP_IDL_MODULE;
  if (idl_is_struct(node)) return TREP_IDL_STRUCT;
  if (idl_is_enum(node)) return TREP_IDL_ENUM;
  if (idl_is_typedef(node)) return TREP_IDL_TYPEDEF;
  if (idl_is_declarator(node) && idl_is_typedef(idl_parent(node))) return TREP_IDL_TYPEDEF_DECLARATOR;
  if (idl_is_base_type(node)) return TREP_IDL_BASE_TYPE;
  if (idl_is_string(node)) return TREP_IDL_STRING;
  if (idl_is_sequence(node)) return TREP_IDL_SEQUENCE;
  return TREP_IDL_OTHER;
}

const char* trep_idl_construct(const void* node) { return idl_construct(node); }

const char* trep_idl_name(const void* node) {
  return idl_is_declaration(node) && idl_name(node) != NULL ? idl_identifier(node) : NULL;
}

uint32_t trep_idl_line(const void* node) { return idl_location(node)->first.line; }

const void* trep_idl_next(const void* node) { return idl_next(node); }

const void* trep_idl_parent(const void* node) { return idl_parent(node); }

const void* trep_idl_module_definitions(const void* module) { return ((const idl_module_t*)module)->definitions; }

const void* trep_idl_struct_members(const void* structure) { return ((const idl_struct_t*)structure)->members; }

int trep_idl_struct_has_base(const void* structure) { return ((const idl_struct_t*)structure)->inherit_spec != NULL; }

int trep_idl_struct_is_final(const void* structure) {
  return ((const idl_struct_t*)structure)->extensibility.value == IDL_FINAL;
}

const void* trep_idl_member_type(const void* member) { return ((const idl_member_t*)member)->type_spec; }

const void* trep_idl_member_declarators(const void* member) { return ((const idl_member_t*)member)->declarators; }

int trep_idl_member_is_plain(const void* member) {
  const idl_member_t* m = member;
  return !m->optional.value && !m->external.value;
}

size_t trep_idl_declarator_dims(const void* declarator, uint32_t* dims, size_t capacity) {
  size_t n = 0;
  const idl_literal_t* size;
  IDL_FOREACH(size, (const idl_literal_t*)((const idl_declarator_t*)declarator)->const_expr) {
    if (n < capacity) dims[n] = size->value.uint32;
    ++n;
  }
  return n;
}

const void* trep_idl_enumerators(const void* enumeration) { return ((const idl_enum_t*)enumeration)->enumerators; }

uint32_t trep_idl_enumerator_value(const void* enumerator) { return ((const idl_enumerator_t*)enumerator)->value.value; }

const void* trep_idl_typedef_type(const void* typedef_declarator) {
  return ((const idl_typedef_t*)idl_parent(typedef_declarator))->type_spec;
}

enum trep_idl_base trep_idl_base_of(const void* base_type) {
  switch (idl_type(base_type)) {
    case IDL_BOOL: return TREP_IDL_BOOL;
    case IDL_CHAR: return TREP_IDL_CHAR;
    case IDL_OCTET: case IDL_UINT8: return TREP_IDL_OCTET;  /* one unsigned byte either way (Foxglove's sequence<uint8>) */
    case IDL_SHORT: case IDL_INT16: return TREP_IDL_INT16;
    case IDL_USHORT: case IDL_UINT16: return TREP_IDL_UINT16;
    case IDL_LONG: case IDL_INT32: return TREP_IDL_INT32;
    case IDL_ULONG: case IDL_UINT32: return TREP_IDL_UINT32;
    case IDL_LLONG: case IDL_INT64: return TREP_IDL_INT64;
    case IDL_ULLONG: case IDL_UINT64: return TREP_IDL_UINT64;
    case IDL_FLOAT: return TREP_IDL_FLOAT;
    case IDL_DOUBLE: return TREP_IDL_DOUBLE;
    default: return TREP_IDL_UNSUPPORTED_BASE;
  }
}

const char* trep_idl_base_name(const void* base_type) {
  switch (idl_type(base_type)) {
    case IDL_INT8: return "int8";
    case IDL_UINT8: return "uint8";
    case IDL_WCHAR: return "wchar";
    case IDL_LDOUBLE: return "long double";
    case IDL_ANY: return "any";
    default: return idl_construct(base_type);
  }
}

uint32_t trep_idl_bound(const void* string_or_sequence) { return idl_bound(string_or_sequence); }

const void* trep_idl_sequence_element(const void* sequence) { return ((const idl_sequence_t*)sequence)->type_spec; }
