tumblegrasp_add_example(01_lookup SOURCES 01_lookup.cpp LIBS tumblegrasp::synthesizer)
