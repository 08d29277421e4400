// A call that must fail: expect_error(status, words, call) runs call(), which must throw
// sgg::detail::Error with `status` and a message containing `words`. Returns the message
// ("" when nothing was thrown) for a test that checks more of it. The failures name `words`,
// which each call site chooses to tell its cases apart.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "core/error.hpp"

namespace sgg::test {

template <class F>
std::string expect_error(detail::Status status, const std::string& words, F&& call) {
    try {
        call();
    } catch (const detail::Error& e) {
        EXPECT_EQ(e.status(), status) << words << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << "no \"" << words << "\" in: " << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no error for " << words;
    return "";
}

}  // namespace sgg::test
