aeropilot_test(nn_mlp_gradient_test SOURCES mlp_gradient_test.cc LIBS aeropilot_nn)
aeropilot_test(nn_adam_test SOURCES adam_test.cc LIBS aeropilot_nn)
aeropilot_test(nn_checkpoint_test SOURCES checkpoint_test.cc LIBS aeropilot_nn)
