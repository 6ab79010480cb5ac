pub fn placeholder_lib_compiles() {}
