# tests of the stepwise module
rigcal_add_test(stepwise_filter_test SOURCES filter_test.cc LIBS rigcal::stepwise)
rigcal_add_test(stepwise_steps_test SOURCES steps_test.cc LIBS rigcal::stepwise)
rigcal_add_test(stepwise_compare_test SOURCES compare_test.cc LIBS rigcal::stepwise)
rigcal_add_test(stepwise_end_to_end_test SOURCES end_to_end_test.cc LIBS rigcal::stepwise rigcal::io)
