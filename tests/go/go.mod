module sgmgrasp_test

go 1.19
