# Header-only pieces every component shares (the project's one exception type).
tumblegrasp_add_component(core INTERFACE)
